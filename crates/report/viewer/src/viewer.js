// The viewer of cpmesh's report.html. It reads the job's glTF (embedded gzipped and in base64 in
// <script id="cpmesh-model">) with three.js's GLTFLoader and its summary (JSON in
// <script id="cpmesh-summary">), and shows every layer (one top-level glTF node per 3D
// output, one child node per part named by its id, properties in `extras`).
//
// The parts of a layer are merged into one mesh and one line set after loading, so that
// a job with 100 000 parts still draws in a few calls; a per-triangle and per-segment
// part index maps a pick back to its part.
//
// After the first frame the page reads its pixels back and writes what it saw into
// <pre id="cpmesh-status"> (JSON): the browser test checks that WebGL drew something.

import {
  Box3, BufferGeometry, Color, DirectionalLight, DoubleSide, Float32BufferAttribute, Group, HemisphereLight, LineBasicMaterial, LineSegments, MathUtils, Mesh, MeshLambertMaterial, PerspectiveCamera, Raycaster, Scene, Sphere, Vector2, Vector3, WebGLRenderer,
} from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

const BACKGROUND = 0xf3f3f0;
const HIGHLIGHT = new Color(0xff3300);
const NO_VALUE = new Color(0xb8b8b8);
// Layers that start hidden: closed solids around the surface that would hide it (the
// spheres of a packing). A tick in the layer list shows them.
const HIDDEN_AT_START = ['spheres.obj'];
const LAYER_COLOURS = [0x4e79a7, 0xf28e2b, 0x59a14f, 0xe15759, 0x76b7b2, 0xedc948, 0xb07aa1, 0xff9da7, 0x9c755f, 0xbab0ac];
const CATEGORY_COLOURS = [0x1f77b4, 0xff7f0e, 0x2ca02c, 0xd62728, 0x9467bd, 0x8c564b, 0xe377c2, 0x7f7f7f, 0xbcbd22, 0x17becf,
  0xaec7e8, 0xffbb78, 0x98df8a, 0xff9896, 0xc5b0d5, 0xc49c94, 0xf7b6d2, 0xc7c7c7, 0xdbdb8d, 0x9edae5];

// Colour modes: the `extras` key each one reads (`layer` is the part's layer).
const MODES = [
  { key: 'layer', label: 'layer', kind: 'category' },
  { key: 'node_type', label: 'node type', kind: 'category' },
  { key: 'sheet', label: 'sheet', kind: 'category' },
  { key: 'flatness', label: 'planarity / flattening error', kind: 'number' },
  { key: 'torsion_deg', label: 'torsion (deg)', kind: 'number' },
];

const status = { ok: false };
function report(extra) {
  Object.assign(status, extra);
  document.getElementById('cpmesh-status').textContent = JSON.stringify(status);
}

function bytesOfBase64(text) {
  const bin = atob(text.replace(/\s+/g, ''));
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

// The embedded model: base64, gzipped when the script says data-encoding="gzip"
// (report.html writes it so; the browser inflates it, nothing is fetched).
async function embeddedModel() {
  const script = document.getElementById('cpmesh-model');
  const bytes = bytesOfBase64(script.textContent);
  if (script.dataset.encoding !== 'gzip') return bytes;
  if (typeof DecompressionStream === 'undefined') {
    throw new Error('this browser cannot inflate the embedded model (no DecompressionStream): ' +
      'open the report in a current Chromium, Firefox or Safari, or open model.glb beside it');
  }
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('gzip'));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === 'class') e.className = v; else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function showValue(v) {
  if (typeof v === 'number') {
    if (Number.isInteger(v)) return String(v);
    const a = Math.abs(v);
    return a !== 0 && (a < 1e-3 || a >= 1e6) ? v.toExponential(3) : v.toPrecision(6).replace(/\.?0+$/, '');
  }
  if (v !== null && typeof v === 'object') return JSON.stringify(v);
  return String(v);
}

// An id as typed by a person: `P12` finds `P012` (same prefix, same number).
function idKey(id) {
  const m = /^(.*?)0*(\d+)$/.exec(String(id));
  return m ? m[1].toUpperCase() + Number(m[2]) : String(id).toUpperCase();
}

class Report {
  constructor(gltf, summary) {
    this.summary = summary;
    this.parts = [];
    this.layers = [];
    this.byId = new Map();
    this.byKey = new Map();
    this.selected = null;
    this.mode = MODES[0];
    this.setUpScene();
    for (const node of gltf.scene.children) this.addLayer(node);
    this.frameAll();
    this.buildPanels();
  }

  setUpScene() {
    const view = document.getElementById('view');
    this.renderer = new WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    this.renderer.setSize(view.clientWidth, view.clientHeight);
    view.append(this.renderer.domElement);
    this.scene = new Scene();
    this.scene.background = new Color(BACKGROUND);
    this.scene.add(new HemisphereLight(0xffffff, 0x777777, 2.2));
    const sun = new DirectionalLight(0xffffff, 1.4);
    sun.position.set(0.4, 1, 0.6);
    this.scene.add(sun);
    this.camera = new PerspectiveCamera(40, view.clientWidth / view.clientHeight, 0.01, 1e6);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.render());
    window.addEventListener('resize', () => {
      this.renderer.setSize(view.clientWidth, view.clientHeight);
      this.camera.aspect = view.clientWidth / view.clientHeight;
      this.camera.updateProjectionMatrix();
      this.render();
    });
    this.raycaster = new Raycaster();
    let down = null;
    this.renderer.domElement.addEventListener('pointerdown', (e) => { down = [e.clientX, e.clientY]; });
    this.renderer.domElement.addEventListener('pointerup', (e) => {
      if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 4) this.pick(e);
      down = null;
    });
  }

  // One glTF top-level node = one layer; its children are the parts (a layer without
  // children is one part, e.g. the CP mesh).
  addLayer(node) {
    node.updateMatrixWorld(true);
    const layer = {
      index: this.layers.length,
      name: node.userData.layer || node.userData.name || node.name,
      title: node.userData.title || node.userData.name || node.name,
      colour: new Color(LAYER_COLOURS[this.layers.length % LAYER_COLOURS.length]),
      parts: [],
    };
    const tri = [], seg = [], triPart = [], segPart = [];
    const partNodes = node.children.length ? node.children : [node];
    const v = new Vector3();
    for (const pn of partNodes) {
      const props = Object.assign({}, pn.userData);
      const id = props.name || pn.name;
      delete props.name;
      const part = { index: this.parts.length, id, layer, props, tri: [tri.length / 9, 0], seg: [seg.length / 6, 0] };
      pn.traverse((o) => {
        if (!(o.isMesh || o.isLineSegments)) return;
        const g = o.geometry, pos = g.attributes.position, idx = g.index;
        const n = idx ? idx.count : pos.count;
        const out = o.isMesh ? tri : seg;
        const owner = o.isMesh ? triPart : segPart;
        const per = o.isMesh ? 3 : 2;
        for (let k = 0; k < n; k++) {
          v.fromBufferAttribute(pos, idx ? idx.getX(k) : k).applyMatrix4(o.matrixWorld);
          out.push(v.x, v.y, v.z);
          if (k % per === 0) owner.push(part.index);
        }
      });
      part.tri[1] = tri.length / 9 - part.tri[0];
      part.seg[1] = seg.length / 6 - part.seg[0];
      this.parts.push(part);
      layer.parts.push(part);
      if (!this.byId.has(id)) this.byId.set(id, []);
      this.byId.get(id).push(part);
      const key = idKey(id);
      if (!this.byKey.has(key)) this.byKey.set(key, []);
      this.byKey.get(key).push(part);
    }
    layer.triPart = Int32Array.from(triPart);
    layer.segPart = Int32Array.from(segPart);
    layer.group = new Group();
    if (tri.length) {
      const g = new BufferGeometry();
      g.setAttribute('position', new Float32BufferAttribute(tri, 3));
      g.setAttribute('color', new Float32BufferAttribute(new Float32Array(tri.length), 3));
      g.computeVertexNormals();
      layer.mesh = new Mesh(g, new MeshLambertMaterial({
        vertexColors: true, side: DoubleSide, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
      }));
      layer.mesh.userData.layer = layer;
      layer.group.add(layer.mesh);
    }
    if (seg.length) {
      const g = new BufferGeometry();
      g.setAttribute('position', new Float32BufferAttribute(seg, 3));
      g.setAttribute('color', new Float32BufferAttribute(new Float32Array(seg.length), 3));
      layer.lines = new LineSegments(g, new LineBasicMaterial({ vertexColors: true }));
      layer.lines.userData.layer = layer;
      layer.group.add(layer.lines);
    }
    layer.group.visible = !HIDDEN_AT_START.includes(layer.name.split('/').pop());
    this.scene.add(layer.group);
    this.layers.push(layer);
  }

  frameAll() {
    const box = new Box3();
    for (const l of this.layers) box.expandByObject(l.group);
    if (box.isEmpty()) box.set(new Vector3(-1, -1, -1), new Vector3(1, 1, 1));
    const sphere = box.getBoundingSphere(new Sphere());
    this.size = sphere.radius;
    this.raycaster.params.Line.threshold = sphere.radius * 0.004;
    const dir = new Vector3(0.9, 0.8, 1.1).normalize();
    const dist = sphere.radius / Math.sin(MathUtils.degToRad(this.camera.fov / 2)) * 1.05;
    this.camera.near = dist / 1000;
    this.camera.far = dist * 100;
    this.camera.position.copy(sphere.center).addScaledVector(dir, dist);
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(sphere.center);
    this.controls.update();
  }

  // The colour of a part in the current mode: categories from a palette in the order
  // of their first value, numbers on a blue-to-red ramp between the smallest and the
  // largest value of all parts.
  recolour() {
    const mode = this.mode;
    const values = this.parts.map((p) => (mode.key === 'layer' ? p.layer.name : p.props[mode.key]));
    const colours = new Array(this.parts.length);
    this.legend = [];
    if (mode.kind === 'category') {
      const seen = new Map();
      values.forEach((v) => { if (v !== undefined && v !== null && v !== '' && !seen.has(v)) seen.set(v, seen.size); });
      const sorted = [...seen.keys()].sort((a, b) => String(a).localeCompare(String(b), undefined, { numeric: true }));
      const colourOf = new Map(sorted.map((v, i) => [v, mode.key === 'layer'
        ? this.layers.find((l) => l.name === v).colour
        : new Color(CATEGORY_COLOURS[i % CATEGORY_COLOURS.length])]));
      values.forEach((v, i) => { colours[i] = colourOf.get(v) || NO_VALUE; });
      this.legend = sorted.map((v) => [String(v), colourOf.get(v)]);
    } else {
      const nums = values.filter((v) => typeof v === 'number' && Number.isFinite(v));
      const lo = nums.length ? Math.min(...nums) : 0, hi = nums.length ? Math.max(...nums) : 1;
      const ramp = (t) => new Color().setHSL((1 - t) * 0.66, 0.85, 0.5);
      values.forEach((v, i) => {
        colours[i] = typeof v === 'number' && Number.isFinite(v) ? ramp(hi > lo ? (v - lo) / (hi - lo) : 0) : NO_VALUE;
      });
      this.legend = nums.length ? [[showValue(lo), ramp(0)], [showValue((lo + hi) / 2), ramp(0.5)], [showValue(hi), ramp(1)]] : [];
    }
    this.colours = colours;
    for (const p of this.parts) this.paint(p, colours[p.index]);
    for (const l of this.layers) {
      if (l.mesh) l.mesh.geometry.attributes.color.needsUpdate = true;
      if (l.lines) l.lines.geometry.attributes.color.needsUpdate = true;
    }
    this.showLegend();
  }

  paint(part, colour) {
    const l = part.layer;
    if (l.mesh && part.tri[1]) {
      const a = l.mesh.geometry.attributes.color.array;
      for (let k = part.tri[0] * 3; k < (part.tri[0] + part.tri[1]) * 3; k++) a.set([colour.r, colour.g, colour.b], 3 * k);
      l.mesh.geometry.attributes.color.needsUpdate = true;
    }
    if (l.lines && part.seg[1]) {
      const a = l.lines.geometry.attributes.color.array;
      for (let k = part.seg[0] * 2; k < (part.seg[0] + part.seg[1]) * 2; k++) a.set([colour.r, colour.g, colour.b], 3 * k);
      l.lines.geometry.attributes.color.needsUpdate = true;
    }
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }

  pick(e) {
    const r = this.renderer.domElement.getBoundingClientRect();
    const ndc = new Vector2(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    const targets = this.layers.filter((l) => l.group.visible).flatMap((l) => [l.mesh, l.lines].filter(Boolean));
    const hit = this.raycaster.intersectObjects(targets, false)[0];
    if (!hit) { this.select(null); return; }
    const l = hit.object.userData.layer;
    const pi = hit.object.isMesh ? l.triPart[hit.faceIndex] : l.segPart[Math.floor(hit.index / 2)];
    this.select(this.parts[pi]);
  }

  select(parts, focus) {
    if (this.selected) for (const p of this.selected) this.paint(p, this.colours[p.index]);
    this.selected = parts ? [].concat(parts) : null;
    const info = document.getElementById('info');
    info.replaceChildren();
    if (this.selected) {
      const box = new Box3();
      for (const p of this.selected) {
        this.paint(p, HIGHLIGHT);
        p.layer.group.visible = true;
        this.layerBox(p, box);
        info.append(this.partTable(p));
      }
      this.syncLayerBoxes();
      if (focus && !box.isEmpty()) {
        const c = box.getCenter(new Vector3());
        this.camera.position.add(c.clone().sub(this.controls.target));
        this.controls.target.copy(c);
        this.controls.update();
      }
    } else {
      info.append(el('p', { class: 'hint' }, 'Click a part or search an id.'));
    }
    this.render();
  }

  layerBox(part, box) {
    const v = new Vector3();
    const add = (obj, first, count, per) => {
      if (!obj || !count) return;
      const pos = obj.geometry.attributes.position;
      for (let k = first * per; k < (first + count) * per; k++) box.expandByPoint(v.fromBufferAttribute(pos, k));
    };
    add(part.layer.mesh, part.tri[0], part.tri[1], 3);
    add(part.layer.lines, part.seg[0], part.seg[1], 2);
  }

  partTable(p) {
    const rows = [['id', p.id], ['layer', p.layer.title]];
    for (const [k, v] of Object.entries(p.props)) {
      if (k !== 'tables') rows.push([k, v]);
    }
    const t = el('table', { class: 'part', 'data-id': p.id });
    for (const [k, v] of rows) {
      if (v !== null && typeof v === 'object' && !Array.isArray(v)) {
        for (const [kk, vv] of Object.entries(v)) t.append(el('tr', {}, el('th', {}, kk), el('td', {}, showValue(vv))));
      } else {
        t.append(el('tr', {}, el('th', {}, k), el('td', {}, showValue(v))));
      }
    }
    const wrap = el('div', {}, t);
    if (p.props.tables) {
      for (const [file, row] of Object.entries(p.props.tables)) {
        const d = el('details', {}, el('summary', {}, file));
        const tt = el('table', { class: 'part' });
        for (const [k, v] of Object.entries(row)) tt.append(el('tr', {}, el('th', {}, k), el('td', {}, showValue(v))));
        d.append(tt);
        wrap.append(d);
      }
    }
    return wrap;
  }

  search(text) {
    const q = text.trim();
    if (!q) return null;
    const found = this.byId.get(q) || this.byKey.get(idKey(q)) || null;
    this.select(found, true);
    if (!found) {
      document.getElementById('info').replaceChildren(el('p', { class: 'missing' }, `No part with id ${q}.`));
    }
    return found;
  }

  syncLayerBoxes() {
    for (const l of this.layers) {
      const box = document.getElementById(`layer-${l.index}`);
      if (box) box.checked = l.group.visible;
    }
  }

  buildPanels() {
    const s = this.summary;
    const sum = document.getElementById('summary');
    sum.append(el('h1', {}, s.project || 'cpmesh job'));
    if (s.description) sum.append(el('p', { class: 'desc' }, s.description));
    const t = el('table', { class: 'summary' });
    for (const st of s.stages || []) {
      for (const [label, value] of st.items) {
        t.append(el('tr', {}, el('th', {}, `${st.id}: ${label}`), el('td', {}, value)));
      }
    }
    sum.append(t);
    const warnings = s.warnings || [];
    const w = el('div', { class: 'warnings' }, el('h2', {}, `warnings (${warnings.length})`));
    for (const [id, text] of warnings) w.append(el('p', {}, `${id}: ${text}`));
    sum.append(w);

    const layers = document.getElementById('layers');
    for (const l of this.layers) {
      const box = el('input', { type: 'checkbox', id: `layer-${l.index}` });
      box.checked = l.group.visible;
      box.addEventListener('change', () => { l.group.visible = box.checked; this.render(); });
      const sw = el('span', { class: 'swatch' });
      sw.style.background = `#${l.colour.getHexString()}`;
      layers.append(el('label', { title: l.name }, box, sw, `${l.title} (${l.parts.length})`));
    }

    const select = document.getElementById('colour-by');
    for (const m of MODES) {
      const has = m.key === 'layer' || this.parts.some((p) => p.props[m.key] !== undefined);
      const o = el('option', { value: m.key }, m.label + (has ? '' : ' (no part has it)'));
      if (!has) o.disabled = true;
      select.append(o);
    }
    select.addEventListener('change', () => {
      this.mode = MODES.find((m) => m.key === select.value);
      this.recolour();
      if (this.selected) for (const p of this.selected) this.paint(p, HIGHLIGHT);
      this.render();
    });

    const input = document.getElementById('search');
    document.getElementById('search-form').addEventListener('submit', (e) => {
      e.preventDefault();
      this.search(input.value);
      history.replaceState(null, '', `#search=${encodeURIComponent(input.value.trim())}`);
    });
    this.recolour();
    this.select(null);
  }

  showLegend() {
    const lg = document.getElementById('legend');
    lg.replaceChildren();
    const shown = this.legend.slice(0, 24);
    for (const [label, colour] of shown) {
      const sw = el('span', { class: 'swatch' });
      sw.style.background = `#${colour.getHexString()}`;
      lg.append(el('span', { class: 'entry' }, sw, label));
    }
    if (this.legend.length > shown.length) lg.append(el('span', { class: 'entry' }, `… ${this.legend.length - shown.length} more`));
  }

  // What the first frame drew: pixels that differ from the background, and how many
  // distinct colours (quantized to 4 bits a channel) there are.
  frameStatistic() {
    const gl = this.renderer.getContext();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const px = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    // The background as drawn: 8-bit sRGB, as the hex constant says.
    const bgRGB = [(BACKGROUND >> 16) & 255, (BACKGROUND >> 8) & 255, BACKGROUND & 255];
    let drawn = 0;
    const colours = new Set();
    for (let i = 0; i < px.length; i += 4) {
      if (Math.abs(px[i] - bgRGB[0]) + Math.abs(px[i + 1] - bgRGB[1]) + Math.abs(px[i + 2] - bgRGB[2]) > 12) drawn++;
      colours.add(((px[i] >> 4) << 8) | ((px[i + 1] >> 4) << 4) | (px[i + 2] >> 4));
    }
    return { width: w, height: h, drawn_pixels: drawn, distinct_colours: colours.size };
  }
}

async function start() {
  const summary = JSON.parse(document.getElementById('cpmesh-summary').textContent);
  const bytes = await embeddedModel();
  const loader = new GLTFLoader();
  loader.parse(bytes.buffer, '', (gltf) => {
    try {
      const r = new Report(gltf, summary);
      window.cpmeshReport = r;
      r.render();
      const frame = r.frameStatistic();
      const first_frame_ms = Math.round(performance.now());
      let search = null;
      const m = /#search=([^&]*)/.exec(location.hash);
      if (m) {
        const q = decodeURIComponent(m[1]);
        document.getElementById('search').value = q;
        const found = r.search(q);
        search = { query: q, found: found ? found.map((p) => p.id) : [] };
      }
      report({
        ok: true, frame, first_frame_ms, layers: r.layers.length, parts: r.parts.length,
        model_bytes: bytes.length, search,
      });
      document.title = `${summary.project || 'cpmesh'} — cpmesh report`;
    } catch (err) {
      report({ ok: false, error: String(err && err.stack || err) });
    }
  }, (err) => report({ ok: false, error: `glTF: ${err && err.message || err}` }));
}

start().catch((err) => report({ ok: false, error: String(err && err.stack || err) }));
