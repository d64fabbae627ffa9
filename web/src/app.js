// The page: compose a scene (examples, a form for the common fields, or JSON), submit it
// as a job (POST /v1/jobs), follow its server-sent events, then show the result: the 3D
// panel (view.js), the flat panel (flat.js), the summary and the downloads. The form and
// the JSON are two views of one scene object, so fields the form does not show (pixel
// matrices, cutters, effects, ...) survive a form edit.

import { FIELDS, cssGradient, curvatureScale, extent, fieldScale } from "./colormap.js";
import { drawFlat } from "./flat.js";

// three.js (2 MB) loads while the first example is solving, not before it is submitted
const viewModule = import("./view.js");

const $ = (sel) => document.querySelector(sel);
const config = JSON.parse($("#config").textContent);
const FINAL = new Set(["done", "failed", "cancelled", "interrupted"]);
const KEY_STORE = "morphsim.apiKey";

const state = {
  scene: null,        // the scene being composed
  badJson: null,      // the JSON box's text when it does not parse (sent as is, for the server to judge)
  source: "form",     // where the last edit came from: "form" or "json"
  job: null,          // {id, units, done} of the shown or running job
  abort: null,        // AbortController of the running job's requests
  result: null, K: 1, view: null,
  firstSolved: false,
};

// -- the API ----------------------------------------------------------------------------------

function api(path, opts = {}) {
  const headers = new Headers(opts.headers || {});
  const key = $("#api-key").value.trim();
  if (key) headers.set("X-API-Key", key);
  return fetch(path, { ...opts, headers });  // relative: works under a path prefix
}

async function detailOf(response) {
  try {
    return (await response.json()).detail;
  } catch {
    return `The server answered HTTP ${response.status}.`;
  }
}

/** The job's final record, from its server-sent events. EventSource cannot send the
 * X-API-Key header, so the stream is read with fetch; polling is the fallback when the
 * stream breaks off before the final state. */
async function follow(id, signal, onRecord, onProgress) {
  let last = null;
  try {
    const r = await api(`v1/jobs/${id}/events`, { signal, headers: { Accept: "text/event-stream" } });
    if (r.ok) {
      const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
      let buf = "";
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        buf += value.replace(/\r\n?/g, "\n");
        let cut;
        while ((cut = buf.indexOf("\n\n")) >= 0) {
          const block = buf.slice(0, cut);
          buf = buf.slice(cut + 2);
          let event = "message", data = "";
          for (const line of block.split("\n")) {
            if (line.startsWith("event:")) event = line.slice(6).trim();
            else if (line.startsWith("data:")) data += line.slice(5).trim();
          }
          if (!data) continue;  // retry: and keep-alive comments
          const payload = JSON.parse(data);
          if (event === "state") { last = payload; onRecord(payload); }
          else if (event === "progress") onProgress(payload);
        }
      }
    }
  } catch (err) {
    if (signal.aborted) throw err;
  }
  while (!last || !FINAL.has(last.state)) {
    if (last) await new Promise((ok) => setTimeout(ok, 500));
    const r = await api(`v1/jobs/${id}`, { signal });
    if (!r.ok) throw new Error(await detailOf(r));
    last = await r.json();
    onRecord(last);
  }
  return last;
}

// -- the form ---------------------------------------------------------------------------------

function num(input) {
  // an empty or unreadable number goes to the server as null, which names the field
  return input.value.trim() === "" ? null : Number(input.value);
}

function option(value, text, selected) {
  const o = document.createElement("option");
  o.value = value;
  o.textContent = text ?? value;
  o.selected = !!selected;
  return o;
}

function bbox(points) {
  const [x0, x1] = extent(points.map((p) => p[0])), [y0, y1] = extent(points.map((p) => p[1]));
  return [x1 - x0, y1 - y0];
}

function fillForm() {
  const sc = state.scene;
  $("#units").value = sc.units ?? "cm";
  const s = sc.surface ?? {};
  const kind = ["plate", "ribbon", "freeform"].includes(s.kind) ? s.kind : "plate";
  $("#surface-kind").value = kind;
  const free = kind === "freeform";
  const [L, W] = free && Array.isArray(s.boundary) && s.boundary.length ? bbox(s.boundary) : [s.length, s.width];
  $("#surface-length").value = L ?? "";
  $("#surface-width").value = W ?? "";
  $("#surface-length").disabled = $("#surface-width").disabled = free;
  const note = $("#freeform-note");
  note.hidden = !free;
  note.textContent = free ? `Outline of ${s.boundary?.length ?? 0} points and ${(s.holes ?? []).length} ` +
    "hole(s), from the JSON; edit it there (the length and width shown are its bounding box)." : "";

  const body = $("#plies tbody");
  body.replaceChildren();
  (sc.plies ?? []).forEach((p, i) => body.append(plyRow(p, i)));

  const mesh = sc.mesh ?? {};
  const sel = $("#mesh-preset");
  sel.replaceChildren(...config.mesh_presets.map((m) => option(m, m, mesh.preset === m)));
  if (!mesh.preset && sc.mesh) sel.prepend(option("", `custom: ${JSON.stringify(mesh)} (JSON)`, true));
  else if (!sc.mesh) sel.value = "default";
}

function plyRow(p, i) {
  const tr = document.createElement("tr");
  tr.dataset.loc = `plies.${i}`;
  const cell = (el) => { const td = document.createElement("td"); td.append(el); tr.append(td); return el; };
  const input = (loc, value, title) => {
    const el = document.createElement("input");
    Object.assign(el, { type: "number", step: "any", value: value ?? "", title: title ?? "" });
    el.dataset.loc = loc;
    return cell(el);
  };
  cell(document.createTextNode(String(i)));
  input(`plies.${i}.thickness`, p.thickness);
  const mat = cell(document.createElement("select"));
  mat.dataset.loc = `plies.${i}.material`;
  const custom = typeof p.material !== "string";
  mat.append(...config.materials.map((m) => option(m, m.replace("_", "/"), p.material === m)));
  if (custom) mat.prepend(option("", "custom (JSON)", true));
  if (typeof p.material === "string" && !config.materials.includes(p.material)) {
    mat.prepend(option(p.material, p.material, true));  // an unknown name: the server will say so
  }
  const kind = p.fibers?.kind ?? "uniform";
  const angle = input(`plies.${i}.fibers.angle`, kind === "uniform" ? p.fibers?.angle : "");
  if (kind !== "uniform") {
    angle.disabled = true;
    angle.type = "text";
    angle.value = `${kind} (JSON)`;
  }
  const shr = p.shrinkage;
  input(`plies.${i}.shrinkage`, typeof shr === "object" && shr ? shr.transverse : (shr ?? 0),
        typeof shr === "object" ? "across the fibers (the fiber-direction part is kept)" : "");
  const rm = cell(document.createElement("button"));
  Object.assign(rm, { type: "button", className: "remove", textContent: "×", title: "Remove this ply" });
  rm.addEventListener("click", () => {
    state.scene.plies.splice(i, 1);
    changed("form", true);
  });
  return tr;
}

/** The form's values written into the scene (fields the form does not show are kept). */
function readForm() {
  const sc = state.scene;
  sc.units = $("#units").value;
  const kind = $("#surface-kind").value;
  const L = num($("#surface-length")), W = num($("#surface-width"));
  if (kind !== "freeform") sc.surface = { kind, length: L, width: W };
  else if (sc.surface?.kind !== "freeform") {
    const a = (L ?? 10) / 2, b = (W ?? 4) / 2;  // the rectangle it was, as a polygon to edit
    sc.surface = { kind: "freeform", boundary: [[-a, -b], [a, -b], [a, b], [-a, b]] };
  }
  document.querySelectorAll("#plies tbody tr").forEach((tr, i) => {
    const p = sc.plies[i];
    const get = (f) => tr.querySelector(`[data-loc="plies.${i}.${f}"]`);
    p.thickness = num(get("thickness"));
    if (get("material").value) p.material = get("material").value;
    if ((p.fibers?.kind ?? "uniform") === "uniform") p.fibers = { kind: "uniform", angle: num(get("fibers.angle")) };
    if (typeof p.shrinkage === "object" && p.shrinkage) p.shrinkage.transverse = num(get("shrinkage"));
    else p.shrinkage = num(get("shrinkage"));
  });
  const preset = $("#mesh-preset").value;
  if (preset) {
    const { size: _size, ...rest } = sc.mesh ?? {};
    sc.mesh = { ...rest, preset };
  }
}

/** After an edit: sync the other view of the scene. */
function changed(source, refill) {
  state.source = source;
  if (refill) fillForm();
  if (source === "form") {
    state.badJson = null;
    $("#scene-json").value = JSON.stringify(state.scene, null, 2);
  }
}

function loadExample(id) {
  const ex = config.examples.find((e) => e.id === id) ?? config.examples[0];
  state.scene = structuredClone(ex.scene);
  clearErrors();
  changed("form", true);
}

function onJsonInput() {
  const text = $("#scene-json").value;
  clearErrors();
  try {
    const parsed = JSON.parse(text);
    if (!parsed || typeof parsed !== "object" || Array.isArray(parsed)) throw new Error("a scene is a JSON object");
    state.scene = parsed;
    state.badJson = null;
    changed("json", true);
    $("#example").value = "";  // the scene is the user's now
  } catch (err) {
    $("#example").value = "";
    state.badJson = text;
    state.source = "json";
    generalErrors([`The JSON does not parse: ${err.message}`]);
  }
}

// -- errors -----------------------------------------------------------------------------------

function clearErrors() {
  document.querySelectorAll(".err, .err-row").forEach((e) => e.remove());
  document.querySelectorAll(".invalid").forEach((e) => {
    e.classList.remove("invalid");
    e.removeAttribute("aria-invalid");
  });
  $("#errors").hidden = true;
  $("#errors").replaceChildren();
}

function generalErrors(lines) {
  const box = $("#errors");
  box.hidden = false;
  for (const line of lines) {
    const p = document.createElement("p");
    p.textContent = line;
    box.append(p);
  }
}

/** The element of the form that a `loc` names, or the closest one above it. */
function fieldFor(path) {
  for (let parts = path.slice(); parts.length; parts.pop()) {
    const el = document.querySelector(`#scene-form [data-loc="${CSS.escape(parts.join("."))}"]`);
    if (el) return el;
  }
  return null;
}

function markField(el, path, msg) {
  el.classList.add("invalid");
  el.setAttribute("aria-invalid", "true");
  const div = document.createElement("div");
  div.className = "err";
  div.dataset.for = path.join(".");
  div.textContent = msg;
  const tr = el.closest("tr");
  if (tr) {
    // in the plies table: a row of its own under the ply, so the columns keep their width
    let row = tr.nextElementSibling;
    if (!row?.classList.contains("err-row")) {
      row = document.createElement("tr");
      row.className = "err-row";
      const td = document.createElement("td");
      td.colSpan = 6;
      row.append(td);
      tr.after(row);
    }
    row.firstChild.append(div);
  } else if (el.tagName === "FIELDSET" || el.tagName === "TABLE") {
    (el.tagName === "TABLE" ? el.parentElement : el).append(div);
  } else {
    el.after(div);
  }
}

/** A 4xx answer's detail: each entry by the field its loc names (FastAPI's shape), the
 * rest (and all of them when the scene came from the JSON box) in the general box. */
function showErrors(detail) {
  clearErrors();
  if (!Array.isArray(detail)) {
    generalErrors([typeof detail === "string" ? detail : JSON.stringify(detail)]);
    return;
  }
  const general = [];
  let first = null;
  for (const d of detail) {
    const loc = Array.isArray(d.loc) ? d.loc : [];
    const path = loc[0] === "body" ? loc.slice(1) : loc;
    const el = path.length && state.badJson === null ? fieldFor(path) : null;
    if (el) {
      markField(el, path, d.msg);
      first ??= el;
    }
    if (!el || state.source === "json") general.push(path.length ? `/${path.join("/")}: ${d.msg}` : d.msg);
  }
  if (general.length) generalErrors(general);
  if (general.length && state.source === "json") $("#json-box").open = true;
  (first ?? $("#errors")).scrollIntoView({ block: "nearest" });
}

// -- solving ----------------------------------------------------------------------------------

function setState(name, text) {
  document.body.dataset.state = name;
  $("#status").textContent = text;
}

async function solve() {
  clearErrors();
  if (state.abort) {  // a new submission replaces a running job
    state.abort.abort();
    if (state.job && !state.job.done) api(`v1/jobs/${state.job.id}`, { method: "DELETE" });
  }
  const abort = (state.abort = new AbortController());
  const body = state.badJson ?? JSON.stringify(state.scene);
  setState("submitting", "Submitting…");
  const bar = $("#progress");
  try {
    const r = await api("v1/jobs", { method: "POST", body, signal: abort.signal,
                                     headers: { "Content-Type": "application/json" } });
    if (r.status === 401) {
      $("#api-key").classList.add("invalid");
      setState("invalid", "This server needs an API key: enter it at the top right.");
      generalErrors([await detailOf(r)]);
      return;
    }
    if (!r.ok) {
      showErrors(await detailOf(r));
      setState("invalid", r.status === 503 ? "The server is busy; try again in a moment."
                                           : "The server did not accept the scene: see the marked fields.");
      return;
    }
    $("#api-key").classList.remove("invalid");
    const job = await r.json();
    state.job = { id: job.id, units: job.units ?? state.scene?.units ?? "cm", done: false };
    document.body.dataset.job = job.id;
    bar.hidden = $("#cancel").hidden = false;
    bar.removeAttribute("value");  // indeterminate until the first residual
    const tol = Math.log10(state.scene?.solver?.tolerance ?? 1e-8);
    let r0 = null;
    const rec = await follow(job.id, abort.signal, (rec) => {
      if (!FINAL.has(rec.state)) setState("running", rec.state === "queued"
        ? `Queued (position ${rec.queue_position ?? 0})…` : "Solving…");
    }, (p) => {
      if (p.residual > 0) {
        // Newton's residual falls from about 1 to the tolerance: its logarithm is progress
        r0 ??= Math.log10(p.residual);
        bar.value = Math.min(1, Math.max(0, (r0 - Math.log10(p.residual)) / (r0 - tol || 1)));
      }
      setState("running", `Solving: iteration ${p.iteration}` +
               (p.residual != null ? `, residual ${fmt(p.residual)}` : "") +
               `, ${(p.elapsed_s ?? 0).toFixed(1)} s`);
    });
    state.job.done = true;
    if (rec.state !== "done") {
      setState("failed", `The job ${rec.state}: ${rec.message}`);
      if (rec.state === "failed") generalErrors([rec.message]);
      return;
    }
    const res = await api(`v1/jobs/${job.id}/result`, { signal: abort.signal });
    if (!res.ok) throw new Error(await detailOf(res));
    await showResult(await res.json());
    setState("solved", `${state.result.status} in ${fmt(state.result.timing.total_s)} s`);
    if (!state.firstSolved) {
      state.firstSolved = true;
      // for the browser tests and docs/web.md: page start to the first solved panel
      // (performance.now() counts from the start of the navigation)
      document.body.dataset.firstSolvedMs = String(Math.round(performance.now()));
    }
  } catch (err) {
    if (abort.signal.aborted) return;
    setState("failed", `Failed: ${err.message}`);
  } finally {
    if (state.abort === abort) {
      state.abort = null;
      bar.hidden = $("#cancel").hidden = true;
    }
  }
}

async function showResult(result) {
  const { PanelView } = await viewModule;
  state.view ??= new PanelView($("#view3d"));
  state.result = result;
  state.K = curvatureScale(result.fields);
  state.view.setResult(result, state.K);
  redraw();
  summary(result);
  document.querySelectorAll(".downloads button").forEach((b) => { b.disabled = false; });
}

function fieldName() {
  return document.querySelector('input[name="field"]:checked').value;
}

function redraw() {
  if (!state.result) return;
  const field = fieldName();
  document.body.dataset.field = field;
  state.view.show(field, $("#ticks").checked);
  drawFlat($("#flat"), state.result, field, state.K);
  const u = state.job?.units ?? "cm";
  const unit = field === "gaussian" ? `1/${u}²` : `1/${u}`;
  const s = fieldScale(field, state.K);
  const [lo, hi] = extent(state.result.fields[field]);
  $("#cb-min").textContent = `−${fmt(s)}`;
  $("#cb-max").textContent = `+${fmt(s)} ${unit}`;
  $("#cb-range").textContent = `${FIELDS[field]}: from ${fmt(lo)} to ${fmt(hi)} ${unit}; ` +
    `colours clipped beyond ±${fmt(s)}`;
}

function summary(result) {
  const u = state.job?.units ?? "cm";
  const s = result.summary;
  const rows = [
    ["Status", `${result.status}: ${result.message}`],
    ["k1", `${fmt(s.k1)} 1/${u}` + (s.k1 > 0 ? ` (radius ${fmt(1 / s.k1)} ${u})` : "")],
    ["k2", `${fmt(s.k2)} 1/${u}`],
    ["dir1 angle", `${fmt(s.dir1_angle)}° from +x in the flat panel`],
    ["Mesh", `${result.mesh.vertices.length} vertices, ${result.mesh.faces.length} faces`],
    ["Solve", `${result.iterations} Newton iterations, residual ${fmt(result.residual)}, ` +
              `${fmt(result.timing.total_s)} s`],
  ];
  if (result.error_estimate) rows.push(["Error estimate", result.error_estimate.message]);
  $("#summary").replaceChildren(...rows.flatMap(([k, v]) => {
    const dt = document.createElement("dt"), dd = document.createElement("dd");
    dt.textContent = k;
    dd.textContent = v;
    return [dt, dd];
  }));
  $("#warnings").replaceChildren(...(result.warnings ?? []).map((w) => {
    const li = document.createElement("li");
    li.textContent = w;
    return li;
  }));
}

function fmt(x) {
  if (typeof x !== "number" || !Number.isFinite(x)) return String(x);
  if (x === 0) return "0";
  const a = Math.abs(x);
  return a >= 1e-3 && a < 1e5 ? String(Number(x.toPrecision(4))) : x.toExponential(2);
}

/** Downloads go through fetch (to send the API key), then a link to the blob. */
async function download(fmtName) {
  if (!state.job) return;
  const r = await api(`v1/jobs/${state.job.id}/result?format=${fmtName}`);
  if (!r.ok) {
    generalErrors([await detailOf(r)]);
    return;
  }
  const cd = r.headers.get("Content-Disposition") ?? "";
  const name = /filename="([^"]+)"/.exec(cd)?.[1] ?? `morph-${state.job.id}.${fmtName}`;
  const a = document.createElement("a");
  a.href = URL.createObjectURL(await r.blob());
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 60_000);
}

// -- wiring -----------------------------------------------------------------------------------

function init() {
  const key = $("#api-key");
  key.value = localStorage.getItem(KEY_STORE) ?? "";
  key.addEventListener("input", () => {
    localStorage.setItem(KEY_STORE, key.value.trim());
    key.classList.remove("invalid");
  });

  const ex = $("#example");
  ex.append(...config.examples.map((e) => option(e.id, e.title)),
            Object.assign(option("", "(your JSON)"), { disabled: true }));
  ex.addEventListener("change", () => loadExample(ex.value));
  $("#upload").addEventListener("change", async (e) => {
    const file = e.target.files[0];
    if (!file) return;
    $("#scene-json").value = await file.text();
    $("#json-box").open = true;
    onJsonInput();
    e.target.value = "";
  });
  $("#scene-json").addEventListener("input", onJsonInput);

  const form = $("#scene-form");
  form.addEventListener("input", (e) => {
    if (!state.scene || e.target.closest("fieldset") === null) return;
    readForm();
    // a change of outline kind or mesh preset changes which fields the form shows
    changed("form", e.target.id === "surface-kind" || e.target.id === "mesh-preset");
  });
  $("#cancel").addEventListener("click", () => {
    if (!state.abort) return;
    state.abort.abort();
    api(`v1/jobs/${state.job.id}`, { method: "DELETE" });
    setState("cancelled", "Cancelled.");
  });
  form.addEventListener("submit", (e) => {
    e.preventDefault();
    solve();
  });
  $("#add-ply").addEventListener("click", () => {
    const plies = (state.scene.plies ??= []);
    plies.push(structuredClone(plies.at(-1) ?? { thickness: 0.1, material: "carbon_epoxy",
                                                 fibers: { kind: "uniform", angle: 0 }, shrinkage: 0 }));
    changed("form", true);
  });
  document.querySelectorAll('input[name="field"], #ticks').forEach((el) => el.addEventListener("change", redraw));
  document.querySelectorAll(".downloads button").forEach((b) => b.addEventListener("click", () => download(b.dataset.format)));
  $("#cb-bar").style.background = cssGradient();
  new ResizeObserver(() => state.result && drawFlat($("#flat"), state.result, fieldName(), state.K)).observe($("#flat"));

  // a first visit shows a solved panel at once: the paper's setup 1 at the preview mesh
  loadExample(config.examples[0].id);
  solve();
}

init();
