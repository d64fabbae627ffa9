// The cured panel in 3D (three.js): the mid-surface coloured by a curvature field, with
// ticks along the principal directions, orbit / zoom / pan with OrbitControls.
//
// It renders on demand (a change of the camera, the field or the size), not in an
// animation loop: a still panel costs no CPU, which matters with a software renderer.

import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { color, extent, fieldScale } from "./colormap.js";
import { borderEdges } from "./flat.js";

// at most about this many ticks: one per cell of a grid over the flat panel, so that a fine
// mesh gets evenly spaced ticks instead of a black fur
const TICK_CELLS = 400;

export class PanelView {
  constructor(container) {
    this.container = container;
    // preserveDrawingBuffer: the canvas keeps its last frame, so that a screenshot or
    // toDataURL reads the panel and not a cleared buffer
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    container.append(this.renderer.domElement);

    this.scene = new THREE.Scene();
    // darker than the page, so that a white (zero-curvature) panel stands out
    this.scene.background = new THREE.Color(0xdde1e7);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01, 100);
    this.camera.up.set(0, 0, 1);  // scenes are +z up (the flat panel lies in xy)
    // a soft even light plus a headlight that moves with the camera: the colours stay
    // readable from every side, and the shading still shows the shape
    this.scene.add(new THREE.AmbientLight(0xffffff, 1.2));
    const head = new THREE.DirectionalLight(0xffffff, 2.2);
    head.position.set(0.8, 0.9, 1);  // off the view axis: shading shows the bend
    this.camera.add(head);
    this.scene.add(this.camera);

    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener("change", () => this.render());

    this.mesh = this.borders = null;
    this.ticks = [];
    this.renders = 0;
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  resize() {
    const w = this.container.clientWidth || 1;
    const h = this.container.clientHeight || 1;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
    this.renders += 1;
    // for the browser tests (tests/browser): a frame with the current field is on screen
    document.body.dataset.renders = String(this.renders);
  }

  /** Show a result (wire format v1); `K` is the curvature scale (colormap.js). */
  setResult(result, K) {
    this.clear();
    this.result = result;
    this.K = K;
    const V = result.mesh.vertices;
    const pos = new Float32Array(V.length * 3);
    V.forEach((p, i) => pos.set(p, 3 * i));
    const geom = new THREE.BufferGeometry();
    geom.setAttribute("position", new THREE.BufferAttribute(pos, 3));
    geom.setAttribute("color", new THREE.BufferAttribute(new Float32Array(V.length * 3), 3));
    geom.setIndex(result.mesh.faces.flat());
    geom.computeVertexNormals();
    geom.computeBoundingSphere();
    const mat = new THREE.MeshLambertMaterial({
      vertexColors: true,
      side: THREE.DoubleSide,
      // pushes the surface back a little so that the ticks, drawn through the vertices,
      // win the depth test on both faces of the panel
      polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
    });
    this.mesh = new THREE.Mesh(geom, mat);
    this.scene.add(this.mesh);
    this.pickTicks();
    this.ticks = [this.makeTicks(result.fields.dir1, 0x111111),
                  this.makeTicks(result.fields.dir2, 0x555555)];
    this.ticks.forEach((t) => this.scene.add(t));
    // the outline and the region borders, as on the flat panel: the shape reads even
    // where the field is 0 (white on a light background)
    const pts = borderEdges(result.mesh.faces, result.fields.region ?? [])
      .flatMap(([a, b]) => [...V[a], ...V[b]]);
    const lines = new THREE.BufferGeometry();
    lines.setAttribute("position", new THREE.Float32BufferAttribute(pts, 3));
    this.borders = new THREE.LineSegments(lines, new THREE.LineBasicMaterial({ color: 0x374151 }));
    this.scene.add(this.borders);
    this.frame(geom.boundingSphere);
  }

  makeTicks(dirs, hex) {
    const pts = [];
    for (const i of this.tickVertices) {
      const p = this.result.mesh.vertices[i], d = dirs[i], h = this.tickHalf;
      pts.push(p[0] - h * d[0], p[1] - h * d[1], p[2] - h * d[2],
               p[0] + h * d[0], p[1] + h * d[1], p[2] + h * d[2]);
    }
    const geom = new THREE.BufferGeometry();
    geom.setAttribute("position", new THREE.Float32BufferAttribute(pts, 3));
    return new THREE.LineSegments(geom, new THREE.LineBasicMaterial({ color: hex }));
  }

  /** The vertices that carry a tick (the first one in each grid cell of the flat panel)
   * and the ticks' half length: 0.3 of the larger of the mean edge and the cell size, so
   * that neighbouring ticks do not touch. */
  pickTicks() {
    const { vertices, faces, rest } = this.result.mesh;
    let sum = 0;
    for (const [a, b] of faces) sum += Math.hypot(...[0, 1, 2].map((k) => vertices[a][k] - vertices[b][k]));
    const edge = faces.length ? sum / faces.length : 0;
    const [x0, x1] = extent(rest.map((p) => p[0])), [y0, y1] = extent(rest.map((p) => p[1]));
    const area = (x1 - x0) * (y1 - y0);
    const cell = Math.sqrt(area / TICK_CELLS) || 1;
    const seen = new Set();
    this.tickVertices = [];
    rest.forEach(([x, y], i) => {
      const key = `${Math.floor((x - x0) / cell)},${Math.floor((y - y0) / cell)}`;
      if (seen.has(key)) return;
      seen.add(key);
      this.tickVertices.push(i);
    });
    this.tickHalf = 0.3 * Math.max(edge, this.tickVertices.length < rest.length ? cell : 0);
  }

  frame(sphere) {
    const r = sphere.radius || 1;
    const dist = r / Math.sin(THREE.MathUtils.degToRad(this.camera.fov / 2)) * 0.85;  // a panel is flatter than its sphere
    const dir = new THREE.Vector3(-0.55, -1.0, 0.8).normalize();
    this.camera.near = dist / 100;
    this.camera.far = dist * 10;
    this.camera.position.copy(sphere.center).addScaledVector(dir, dist);
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(sphere.center);
    this.controls.update();
  }

  /** Colour by `field` (k1, k2, mean, gaussian); `ticks` shows the principal directions
   * of that field: dir1 for k1, dir2 for k2, both for mean and Gaussian. */
  show(field, ticks) {
    if (!this.mesh) return;
    const values = this.result.fields[field];
    const s = fieldScale(field, this.K);
    const attr = this.mesh.geometry.getAttribute("color");
    const c = new THREE.Color();
    values.forEach((v, i) => {
      const [r, g, b] = color(v, s);
      // the map is given in sRGB; three.js works in linear colour and converts on output
      c.setRGB(r / 255, g / 255, b / 255, THREE.SRGBColorSpace);
      attr.setXYZ(i, c.r, c.g, c.b);
    });
    attr.needsUpdate = true;
    this.ticks[0].visible = ticks && field !== "k2";
    this.ticks[1].visible = ticks && field !== "k1";
    this.render();
  }

  clear() {
    for (const obj of [this.mesh, this.borders, ...this.ticks]) {
      if (!obj) continue;
      this.scene.remove(obj);
      obj.geometry.dispose();
      obj.material.dispose();
    }
    this.mesh = this.borders = null;
    this.ticks = [];
  }
}
