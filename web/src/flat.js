// The flat (rest) panel on a 2D canvas: each triangle filled with the field's colour at
// its vertices' mean, and the borders between regions (fields.region per face: cutters,
// borders between pixels of different angle) drawn over it, the outline and holes
// thicker. It shows where on the flat sheet the curvature comes from.

import { color, fieldScale } from "./colormap.js";

export function drawFlat(canvas, result, field, K) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth, h = canvas.clientHeight;
  canvas.width = Math.round(w * dpr);
  canvas.height = Math.round(h * dpr);
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = "#f3f4f6";
  ctx.fillRect(0, 0, w, h);
  if (!result) return;

  const rest = result.mesh.rest, faces = result.mesh.faces;
  const region = result.fields.region ?? [];
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const [x, y] of rest) {
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
  }
  const pad = 12;
  const scale = Math.min((w - 2 * pad) / (x1 - x0 || 1), (h - 2 * pad) / (y1 - y0 || 1));
  const ox = (w - scale * (x1 - x0)) / 2, oy = (h - scale * (y1 - y0)) / 2;
  // +y up, as in Rhino's top view
  const X = (i) => ox + scale * (rest[i][0] - x0);
  const Y = (i) => h - (oy + scale * (rest[i][1] - y0));

  const values = result.fields[field], s = fieldScale(field, K);
  faces.forEach(([a, b, c]) => {
    const rgb = color((values[a] + values[b] + values[c]) / 3, s);
    ctx.fillStyle = ctx.strokeStyle = `rgb(${rgb})`;
    ctx.beginPath();
    ctx.moveTo(X(a), Y(a)); ctx.lineTo(X(b), Y(b)); ctx.lineTo(X(c), Y(c));
    ctx.closePath();
    ctx.fill();
    ctx.lineWidth = 0.6;  // closes the hairline gaps anti-aliasing leaves between triangles
    ctx.stroke();
  });

  ctx.strokeStyle = "#1f2937";
  ctx.lineCap = "round";
  for (const [a, b, outline] of borderEdges(faces, region)) {
    ctx.lineWidth = outline ? 2 : 1.25;
    ctx.beginPath();
    ctx.moveTo(X(a), Y(a)); ctx.lineTo(X(b), Y(b));
    ctx.stroke();
  }
}

/** The edges to outline, `[a, b, outline]`: those on the outline or a hole (one face) and
 * those between faces of different regions (a cutter, a border between pixels). */
export function borderEdges(faces, region) {
  const edges = new Map();
  faces.forEach((f, k) => {
    for (let j = 0; j < 3; j++) {
      const a = f[j], b = f[(j + 1) % 3];
      const key = a < b ? `${a},${b}` : `${b},${a}`;
      const e = edges.get(key);
      if (e) e.push(region[k]); else edges.set(key, [region[k]]);
    }
  });
  const out = [];
  for (const [key, regions] of edges) {
    const outline = regions.length === 1;
    if (outline || regions[0] !== regions[1]) out.push([...key.split(",").map(Number), outline]);
  }
  return out;
}
