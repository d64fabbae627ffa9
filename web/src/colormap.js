// The colour map and the scale of each field, shared by the 3D and the flat view.
//
// The map is the one the exports use (server/exports.py): white at 0, red (180, 4, 38) at
// +K, blue (59, 76, 192) at -K, clipped beyond, so that a downloaded OBJ/PLY/GLB/3DM looks
// like the page (the files colour by k1).
//
// K is one scale for k1, k2 and mean (the 95th percentile over the vertices of
// max(|k1|, |k2|), robust to spikes at the boundary), and K^2 for the Gaussian curvature:
// with a scale per field, k2 = 1e-6 of a cylinder would fill the panel with colour and look
// as strong as its k1.

export const RED = [180, 4, 38];
export const BLUE = [59, 76, 192];
export const FIELDS = {
  k1: "k1 (larger principal curvature)",
  k2: "k2 (smaller principal curvature)",
  mean: "mean curvature (k1 + k2) / 2",
  gaussian: "Gaussian curvature k1 k2",
};

/** [min, max] of numbers (a loop: Math.min(...v) overflows the stack on large meshes). */
export function extent(values) {
  let lo = Infinity, hi = -Infinity;
  for (const v of values) {
    if (v < lo) lo = v;
    if (v > hi) hi = v;
  }
  return [lo, hi];
}

function percentile(values, p) {
  const a = Float64Array.from(values).sort();
  if (!a.length) return 0;
  const x = (p / 100) * (a.length - 1);  // linear interpolation, as numpy's default
  const i = Math.floor(x);
  return i + 1 < a.length ? a[i] + (x - i) * (a[i + 1] - a[i]) : a[i];
}

export function curvatureScale(fields) {
  const m = fields.k1.map((k, i) => Math.max(Math.abs(k), Math.abs(fields.k2[i])));
  const K = percentile(m, 95);
  return K > 0 && Number.isFinite(K) ? K : 1;
}

/** The scale of `field`: K, or K^2 for the Gaussian curvature. */
export function fieldScale(field, K) {
  return field === "gaussian" ? K * K : K;
}

/** [r, g, b] in 0..255 for value v on the scale s. */
export function color(v, s) {
  const t = Math.max(-1, Math.min(1, v / s));
  const end = t >= 0 ? RED : BLUE;
  const a = Math.abs(t);
  return end.map((c) => Math.round(255 + a * (c - 255)));
}

export function cssGradient() {
  return `linear-gradient(to right, rgb(${BLUE}), #fff, rgb(${RED}))`;
}
