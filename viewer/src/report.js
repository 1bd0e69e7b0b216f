// facerig report viewer: the stage report, the previews, and the animations side by side.
//
// Reads window.FACERIG_VIEWER (viewer/data.js, format facerig.viewer version 1, see
// docs/pipeline.md) and files through window.facerigReadFile (viewer/boot.js: fetch over http,
// the offline bundle from disk). Each model is a glTF 2.0 skin written by facerig
// (retarget/export_gltf.h): joint "feature_<id>" per feature, translation-only, up to 8
// influences per vertex (JOINTS_0/1, WEIGHTS_0/1). three.js skins with 4, so the first four
// weights that GLTFLoader renormalises are restored and the shader takes all eight: the page
// shows eq. (6) as written, not an approximation of it.
//
// State for tests and scripts: window.facerigViewer (ready, frame, frameCount, playing, speed,
// toggles, loadMs, renders).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const data = window.FACERIG_VIEWER;
const $ = (id) => document.getElementById(id);

const state = {
  ready: false,
  error: null,
  frame: 0,
  frameCount: 0,
  fps: 30,
  playing: true,
  speed: 1,
  toggles: { features: false, segments: false, heatmap: false },
  loadMs: null,
  renders: 0,
  models: [],
};
window.facerigViewer = state;

function fail(message) {
  state.error = message;
  const el = $('status');
  el.textContent = 'viewer error: ' + message;
  el.classList.add('error');
  console.error('facerig viewer: ' + message);
}

// ---- numbers and the stage report ------------------------------------------------------

function fmt(x) {
  if (typeof x !== 'number') return String(x);
  if (!Number.isFinite(x)) return String(x);
  if (Number.isInteger(x)) return x.toLocaleString('en');
  const a = Math.abs(x);
  if (a >= 100) return x.toFixed(1);
  if (a >= 1) return x.toFixed(2);
  if (a === 0) return '0';
  return x.toPrecision(3);
}

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) {
    if (c === null || c === undefined) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

const STAT_KEYS = ['count', 'mean', 'median', 'p95', 'max', 'rms'];
function statKey(k) { return k.endsWith('_mm') ? k.slice(0, -3) : k; }
function isPlainObject(v) { return v !== null && typeof v === 'object' && !Array.isArray(v); }

// An object with at least two of mean/median/p95/max/rms as numbers: an error summary.
function stats(obj) {
  if (!isPlainObject(obj)) return null;
  const s = {};
  for (const [k, v] of Object.entries(obj)) {
    const key = statKey(k);
    if (STAT_KEYS.includes(key) && typeof v === 'number') s[key] = v;
  }
  const n = ['mean', 'median', 'p95', 'max', 'rms'].filter((k) => k in s).length;
  return n >= 2 ? s : null;
}

function statsText(s) {
  const text = ['mean', 'median', 'p95', 'max', 'rms']
    .filter((k) => k in s).map((k) => `${k} ${fmt(s[k])}`).join(' · ') + ' mm';
  return 'count' in s ? `${text} (${fmt(s.count)} values)` : text;
}

// Rows of the accuracy table: every error summary in every stage, with its path.
function collectAccuracy(stages) {
  const rows = [];
  function walk(v, stage, path) {
    const s = stats(v);
    if (s) {
      const extra = {};
      if (isPlainObject(v) && typeof v.missing === 'number') extra.missing = v.missing;
      rows.push({ stage, what: path.join(' › ') || '(stage)', s, extra });
    }
    if (isPlainObject(v)) {
      for (const [k, c] of Object.entries(v)) if (isPlainObject(c)) walk(c, stage, path.concat(k));
    }
  }
  for (const st of stages) walk(st, st.stage, []);
  return rows;
}

function renderAccuracy(stages) {
  const rows = collectAccuracy(stages);
  const table = $('accuracy');
  if (rows.length === 0) {
    $('accuracy-section').append(el('p', { class: 'muted' }, 'No accuracy figures in this report (no ground truth).'));
    table.remove();
    return;
  }
  const cols = ['mean', 'median', 'p95', 'max', 'rms'].filter((k) => rows.some((r) => k in r.s));
  table.append(el('tr', {}, el('th', {}, 'stage'), el('th', {}, 'measure'),
    ...cols.map((c) => el('th', { class: 'num' }, c + ' (mm)')), el('th', { class: 'num' }, 'missing')));
  for (const r of rows) {
    table.append(el('tr', {}, el('td', {}, r.stage), el('td', {}, r.what),
      ...cols.map((c) => el('td', { class: 'num' }, c in r.s ? fmt(r.s[c]) : '')),
      el('td', { class: 'num' }, 'missing' in r.extra ? fmt(r.extra.missing) : '')));
  }
}

// A path inside the output folder as a relative link; other strings as text.
function stringNode(v) {
  for (const root of [data.folder, data.folder_abs]) {
    if (typeof root === 'string' && root && v.startsWith(root.replace(/\/$/, '') + '/')) {
      const rel = v.slice(root.replace(/\/$/, '').length + 1);
      const url = rel.split('/').map(encodeURIComponent).join('/');
      return el('a', { href: url }, rel);
    }
  }
  return document.createTextNode(v);
}

function detailsTable(entries) {
  const t = el('table');
  for (const [k, x] of entries) {
    t.append(el('tr', {}, el('td', {}, k), el('td', { class: typeof x === 'number' ? 'num' : '' }, valueNode(x))));
  }
  return t;
}

function valueNode(v) {
  if (isPlainObject(v)) {
    const s = stats(v);
    const entries = Object.entries(v);
    if (s) {
      // An error summary: its figures inline, other scalars after them, nested tables folded.
      const span = el('span', {}, statsText(s));
      const statKeys = new Set(Object.keys(v).filter((k) => statKey(k) in s));
      for (const [k, x] of entries) {
        if (statKeys.has(k)) continue;
        if (isPlainObject(x)) {
          span.append(el('details', {}, el('summary', {}, `${k} (${Object.keys(x).length})`), detailsTable(Object.entries(x))));
        } else {
          span.append(` · ${k} `, valueNode(x));
        }
      }
      return span;
    }
    if (entries.length > 6 || entries.some(([, x]) => isPlainObject(x))) {
      return el('details', {}, el('summary', {}, `${entries.length} entries`), detailsTable(entries));
    }
    const dl = el('dl', { class: 'kv' });
    for (const [k, x] of entries) dl.append(el('dt', {}, k), el('dd', {}, valueNode(x)));
    return dl;
  }
  if (Array.isArray(v)) {
    if (v.every((x) => typeof x !== 'object')) return document.createTextNode(v.map(fmt).join(', '));
    return document.createTextNode(`${v.length} items`);
  }
  if (v === null) return document.createTextNode('none');
  if (typeof v === 'string') return stringNode(v);
  return document.createTextNode(fmt(v));
}

function renderStages(report) {
  const stages = Array.isArray(report.stages) ? report.stages : [];
  const table = $('stages');
  const longest = Math.max(1e-9, ...stages.map((s) => (typeof s.seconds === 'number' ? s.seconds : 0)));
  table.append(el('tr', {}, el('th', { class: 'num' }, '#'), el('th', {}, 'stage'),
    el('th', { class: 'num' }, 'time (s)'), el('th', {}, 'results')));
  stages.forEach((s, i) => {
    const dl = el('dl', { class: 'kv' });
    for (const [k, v] of Object.entries(s)) {
      if (k === 'stage' || k === 'seconds') continue;
      dl.append(el('dt', {}, k), el('dd', {}, valueNode(v)));
    }
    const secs = typeof s.seconds === 'number' ? s.seconds : null;
    const bar = secs === null ? null
      : el('span', { class: 'bar', style: `width:${Math.max(1, Math.round(80 * secs / longest))}px` });
    table.append(el('tr', {}, el('td', { class: 'num' }, i + 1), el('td', {}, s.stage ?? ''),
      el('td', { class: 'num' }, secs === null ? '' : fmt(secs), bar), el('td', {}, dl)));
  });
  $('raw').textContent = JSON.stringify(report, null, 2);
  renderAccuracy(stages);
  return stages;
}

function renderPreviews(previews) {
  const box = $('previews');
  if (!previews.length) {
    box.append(el('p', { class: 'muted' }, 'No preview images.'));
    return;
  }
  for (const p of previews) {
    const url = p.file.split('/').map(encodeURIComponent).join('/');
    const img = el('img', { src: url, alt: p.caption || p.file });
    const figure = el('figure', {}, el('a', { href: url, target: '_blank' }, img),
      el('figcaption', {}, p.caption ? `${p.caption} (${p.file})` : p.file));
    // Side-by-side previews (three renders in a row) take two columns.
    img.addEventListener('load', () => {
      if (img.naturalWidth > 1.6 * img.naturalHeight) figure.classList.add('wide');
    });
    box.append(figure);
  }
}

function renderHeader(report, stages) {
  document.title = data.title ? `facerig: ${data.title}` : 'facerig report';
  $('title').textContent = data.title || '';
  const total = typeof report.total_seconds === 'number' ? report.total_seconds
    : stages.reduce((a, s) => a + (typeof s.seconds === 'number' ? s.seconds : 0), 0);
  $('summary').textContent = `${stages.length} stages in ${fmt(total)} s`;
  $('footer').textContent = `Written by ${data.generator}; three.js ${data.three}. ` +
    'Opens from disk or a local web server; loads nothing from the internet.';
}

// ---- three.js: skinning with eight influences ------------------------------------------

const SKIN8_PARS = `#include <skinning_pars_vertex>
#ifdef USE_SKINNING
attribute vec4 skinIndex1;
attribute vec4 skinWeight1;
#endif`;
const SKIN8_BASE = `#include <skinbase_vertex>
#ifdef USE_SKINNING
mat4 boneMat1X = getBoneMatrix( skinIndex1.x );
mat4 boneMat1Y = getBoneMatrix( skinIndex1.y );
mat4 boneMat1Z = getBoneMatrix( skinIndex1.z );
mat4 boneMat1W = getBoneMatrix( skinIndex1.w );
#endif`;
const SKIN8_NORMAL = `#ifdef USE_SKINNING
mat4 skinMatrix = skinWeight.x * boneMatX + skinWeight.y * boneMatY + skinWeight.z * boneMatZ + skinWeight.w * boneMatW
  + skinWeight1.x * boneMat1X + skinWeight1.y * boneMat1Y + skinWeight1.z * boneMat1Z + skinWeight1.w * boneMat1W;
skinMatrix = bindMatrixInverse * skinMatrix * bindMatrix;
objectNormal = vec4( skinMatrix * vec4( objectNormal, 0.0 ) ).xyz;
#ifdef USE_TANGENT
objectTangent = vec4( skinMatrix * vec4( objectTangent, 0.0 ) ).xyz;
#endif
#endif`;
const SKIN8_VERTEX = `#ifdef USE_SKINNING
vec4 skinVertex = bindMatrix * vec4( transformed, 1.0 );
vec4 skinned = boneMatX * skinVertex * skinWeight.x + boneMatY * skinVertex * skinWeight.y
  + boneMatZ * skinVertex * skinWeight.z + boneMatW * skinVertex * skinWeight.w
  + boneMat1X * skinVertex * skinWeight1.x + boneMat1Y * skinVertex * skinWeight1.y
  + boneMat1Z * skinVertex * skinWeight1.z + boneMat1W * skinVertex * skinWeight1.w;
transformed = ( bindMatrixInverse * skinned ).xyz;
#endif`;

function patchEightInfluences(material) {
  material.onBeforeCompile = (shader) => {
    const chunks = ['#include <skinning_pars_vertex>', '#include <skinbase_vertex>',
      '#include <skinnormal_vertex>', '#include <skinning_vertex>'];
    for (const c of chunks) {
      if (!shader.vertexShader.includes(c)) throw new Error(`three.js shader has no ${c}; the viewer needs r150 or later`);
    }
    shader.vertexShader = shader.vertexShader
      .replace(chunks[0], SKIN8_PARS).replace(chunks[1], SKIN8_BASE)
      .replace(chunks[2], SKIN8_NORMAL).replace(chunks[3], SKIN8_VERTEX);
  };
  material.customProgramCacheKey = () => 'facerig-skin8';
  material.needsUpdate = true;
}

// GLTFLoader renormalised WEIGHTS_0 alone (mesh.normalizeSkinWeights); facerig's weights sum to
// one over both sets, so the first four are scaled back by 1 - sum(WEIGHTS_1).
function useEightInfluences(mesh) {
  const g = mesh.geometry;
  const j1 = g.getAttribute('joints_1');
  const w1 = g.getAttribute('weights_1');
  if (!mesh.isSkinnedMesh || !j1 || !w1) return false;
  const w0 = g.getAttribute('skinWeight');
  let beyondFour = 0;
  let sumError = 0;
  for (let i = 0; i < w0.count; ++i) {
    const second = w1.getX(i) + w1.getY(i) + w1.getZ(i) + w1.getW(i);
    const rest = 1 - second;
    w0.setXYZW(i, w0.getX(i) * rest, w0.getY(i) * rest, w0.getZ(i) * rest, w0.getW(i) * rest);
    if (second > 0) beyondFour += 1;
    const sum = w0.getX(i) + w0.getY(i) + w0.getZ(i) + w0.getW(i) + second;
    sumError = Math.max(sumError, Math.abs(sum - 1));
  }
  w0.needsUpdate = true;
  g.setAttribute('skinIndex1', j1);
  g.setAttribute('skinWeight1', w1);
  // For tests: how many vertices use the second set, and how far the eight weights are from
  // summing to one.
  mesh.userData.facerigSkin = { beyondFour, sumError };
  return true;
}

function prepareMaterial(material, eight) {
  material.side = THREE.DoubleSide;
  // Push the face back a little so points and lines drawn on its surface win the depth test.
  material.polygonOffset = true;
  material.polygonOffsetFactor = 1;
  material.polygonOffsetUnits = 2;
  if (eight) patchEightInfluences(material);
}

// ---- overlays --------------------------------------------------------------------------

const FEATURE_COLOUR = 0xff2bd6;
const SEGMENT_COLOUR = 0xffffff;
const SURFACE_LIFT_M = 0.0008;  // points and lines sit 0.8 mm above the surface

function discTexture() {
  const c = document.createElement('canvas');
  c.width = c.height = 64;
  const g = c.getContext('2d');
  g.fillStyle = '#fff';
  g.beginPath();
  g.arc(32, 32, 28, 0, 2 * Math.PI);
  g.fill();
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  return t;
}

// Heat ramp of rig/evaluate.cc HeatmapColors (blue, cyan, yellow, red), linear colour space.
function heatLut(size) {
  const stops = [[40, 60, 200], [40, 200, 220], [240, 220, 40], [210, 30, 30]];
  const lut = new Float32Array(3 * size);
  const c = new THREE.Color();
  for (let i = 0; i < size; ++i) {
    const x = (i / (size - 1)) * 3;
    const k = Math.min(2, Math.floor(x));
    const f = x - k;
    const rgb = [0, 1, 2].map((j) => (stops[k][j] * (1 - f) + stops[k + 1][j] * f) / 255);
    c.setRGB(rgb[0], rgb[1], rgb[2], THREE.SRGBColorSpace);
    lut.set([c.r, c.g, c.b], 3 * i);
  }
  return lut;
}
const LUT_SIZE = 1024;
const LUT = heatLut(LUT_SIZE);
const GREY = new THREE.Color().setRGB(160 / 255, 160 / 255, 160 / 255, THREE.SRGBColorSpace);

function readErrors(buffer, info) {
  const n = info.frames * info.vertices;
  if (buffer.byteLength !== 2 * n) {
    throw new Error(`${info.file} has ${buffer.byteLength} bytes, expected ${2 * n} (${info.frames} frames x ${info.vertices} vertices)`);
  }
  const view = new DataView(buffer);
  const out = new Uint16Array(n);
  for (let i = 0; i < n; ++i) out[i] = view.getUint16(2 * i, true);
  return out;
}

// ---- one view --------------------------------------------------------------------------

class View {
  constructor(model, index, container) {
    this.model = model;
    this.index = index;
    this.canvas = el('canvas', { 'data-model': String(index), 'aria-label': model.label });
    this.info = el('div', { class: 'info' });
    this.box = el('div', { class: 'view', id: `view-${index}` }, this.canvas,
      el('div', { class: 'label' }, model.label), this.info);
    container.append(this.box);
    this.renderer = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.renderer.setClearColor(0x2a2f3a, 1);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(28, 1, 0.005, 20);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x50505a, 1.7));
    const key = new THREE.DirectionalLight(0xffffff, 2.2);
    key.position.set(0.35, 0.45, 1);
    this.scene.add(key);
    const fill = new THREE.DirectionalLight(0xdfe8ff, 0.6);
    fill.position.set(-0.8, -0.1, 0.4);
    this.scene.add(fill);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.heatFrame = -1;
  }

  async load(loader) {
    const buffer = await window.facerigReadFile(this.model.glb);
    const gltf = await new Promise((resolve, reject) => loader.parse(buffer, '', resolve, reject));
    this.gltf = gltf;
    this.scene.add(gltf.scene);
    // A character's own file: the face node the model names, among the character's other parts.
    let root = gltf.scene;
    if (this.model.focus) {
      root = gltf.scene.getObjectByName(THREE.PropertyBinding.sanitizeNodeName(this.model.focus));
      if (!root) throw new Error(`${this.model.glb} has no node ${this.model.focus}`);
    }
    this.root = root;
    let mesh = null;
    root.traverse((o) => { if (!mesh && (o.isSkinnedMesh || o.isMesh)) mesh = o; });
    if (!mesh) throw new Error(`${this.model.glb} has no mesh`);
    this.mesh = mesh;
    this.eight = useEightInfluences(mesh);
    this.baseMaterial = mesh.material;
    prepareMaterial(this.baseMaterial, this.eight);
    gltf.scene.traverse((o) => {
      if (!o.isMesh) return;
      o.frustumCulled = false;
      if (o !== mesh && useEightInfluences(o) && o.material !== this.baseMaterial) patchEightInfluences(o.material);
    });

    const clip = this.model.animation
      ? gltf.animations.find((a) => a.name === this.model.animation) : gltf.animations[0];
    if (!clip) throw new Error(`${this.model.glb} has no animation ${this.model.animation || ''}`);
    this.mixer = new THREE.AnimationMixer(gltf.scene);
    this.action = this.mixer.clipAction(clip);
    this.action.play();
    const times = clip.tracks.length ? clip.tracks[0].times : new Float32Array([0]);
    this.frameCount = times.length;
    this.fps = times.length > 1 ? (times.length - 1) / (times[times.length - 1] - times[0]) : 30;
    this.duration = times[times.length - 1] - times[0];
    this.frameNames = Array.isArray(clip.userData.frameNames) ? clip.userData.frameNames : [];
    // A sequence of meshes (a take's scans) shows one node a frame by its scale: the others
    // are hidden rather than drawn at scale 0.
    this.frameNodes = clip.tracks.length && clip.tracks.every((k) => k.name.endsWith('.scale'))
      ? clip.tracks.map((k) => gltf.scene.getObjectByName(THREE.PropertyBinding.parseTrackName(k.name).nodeName))
        .filter((o) => o) : [];
    // Scans reduced for the viewer keep a few triangles turned over: draw both sides.
    for (const n of this.frameNodes) n.traverse((o) => { if (o.isMesh) o.material.side = THREE.DoubleSide; });

    this.frameCamera();
    this.buildOverlays();
    if (this.model.error) {
      this.errors = readErrors(await window.facerigReadFile(this.model.error.file), this.model.error);
      if (this.model.error.vertices !== mesh.geometry.getAttribute('position').count) {
        throw new Error(`${this.model.error.file} is for ${this.model.error.vertices} vertices, ${this.model.glb} has ${mesh.geometry.getAttribute('position').count}`);
      }
      this.baseColour = mesh.geometry.getAttribute('color') || null;
      this.heatColour = new THREE.BufferAttribute(new Float32Array(3 * this.model.error.vertices), 3);
      this.heatMaterial = new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.85, metalness: 0 });
      prepareMaterial(this.heatMaterial, this.eight);
    }
    let v = 0;
    let f = 0;
    (this.model.focus ? root : mesh).traverse((o) => {  // a face node's primitives together
      if (!o.isMesh) return;
      const n = o.geometry.getAttribute('position').count;
      v += n;
      f += o.geometry.index ? o.geometry.index.count / 3 : n / 3;
    });
    const joints = mesh.isSkinnedMesh ? mesh.skeleton.bones.length : 0;
    this.info.textContent = `${fmt(v)} vertices · ${fmt(f)} triangles · ${fmt(joints)} joints` +
      (this.eight ? ' · 8 influences' : '');
  }

  frameCamera() {
    let box;
    if (this.model.focus) {  // the face node with all its primitives, as the character places it
      this.root.updateWorldMatrix(true, true);
      box = new THREE.Box3().setFromObject(this.root);
    } else {
      box = new THREE.Box3().setFromBufferAttribute(this.mesh.geometry.getAttribute('position'));
      this.mesh.updateWorldMatrix(true, false);
      box.applyMatrix4(this.mesh.matrixWorld);
    }
    this.centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    this.radius = Math.max(size.x, size.y, size.z) / 2;
    const fov = THREE.MathUtils.degToRad(this.camera.fov);
    const dist = (Math.max(size.y, size.x) / 2) / Math.tan(fov / 2) * 1.12 + size.z / 2;
    // A little from the right and above, so the shape reads as 3D; the face looks along +z.
    const view = new THREE.Vector3(0, 0, dist)
      .applyAxisAngle(new THREE.Vector3(1, 0, 0), THREE.MathUtils.degToRad(-6))
      .applyAxisAngle(new THREE.Vector3(0, 1, 0), THREE.MathUtils.degToRad(18));
    this.camera.position.copy(this.centre).add(view);
    this.camera.near = dist / 50;
    this.camera.far = dist * 20;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(this.centre);
    this.controls.update();
  }

  buildOverlays() {
    const feats = this.model.features;
    this.bones = null;
    if (!feats || !this.mesh.isSkinnedMesh) return;
    const bones = feats.ids.map((id) => this.mesh.skeleton.getBoneByName(`feature_${id}`));
    const missing = bones.filter((b) => !b).length;
    if (missing) {
      console.warn(`facerig viewer: ${this.model.glb} lacks ${missing} feature joints; no overlays`);
      return;
    }
    this.bones = bones;
    const normal = this.mesh.geometry.getAttribute('normal');
    this.lift = feats.vertices.map((v) => (normal ? new THREE.Vector3().fromBufferAttribute(normal, v).multiplyScalar(SURFACE_LIFT_M) : new THREE.Vector3()));
    this.pointPos = new Float32Array(3 * bones.length);
    const pg = new THREE.BufferGeometry();
    pg.setAttribute('position', new THREE.BufferAttribute(this.pointPos, 3));
    this.points = new THREE.Points(pg, new THREE.PointsMaterial({
      color: FEATURE_COLOUR, size: 7, sizeAttenuation: false, map: discTexture(), alphaTest: 0.5,
    }));
    this.points.frustumCulled = false;
    this.points.visible = false;
    this.points.renderOrder = 2;
    this.scene.add(this.points);
    const edges = new Map();
    for (const t of feats.segments) {
      for (let e = 0; e < 3; ++e) {
        const a = Math.min(t[e], t[(e + 1) % 3]), b = Math.max(t[e], t[(e + 1) % 3]);
        edges.set(a * 1000003 + b, [a, b]);
      }
    }
    this.edges = [...edges.values()];
    this.linePos = new Float32Array(6 * this.edges.length);
    const lg = new THREE.BufferGeometry();
    lg.setAttribute('position', new THREE.BufferAttribute(this.linePos, 3));
    this.lines = new THREE.LineSegments(lg, new THREE.LineBasicMaterial({ color: SEGMENT_COLOUR, transparent: true, opacity: 0.8 }));
    this.lines.frustumCulled = false;
    this.lines.visible = false;
    this.lines.renderOrder = 1;
    this.scene.add(this.lines);
  }

  // Poses the model at time t (seconds) and frame index `frame`.
  pose(t, frame) {
    this.action.time = Math.min(Math.max(t, 0), this.duration);
    this.mixer.update(0);
    for (const o of this.frameNodes) o.visible = o.scale.x > 0;
    this.scene.updateMatrixWorld(true);
    if (this.bones && (state.toggles.features || state.toggles.segments)) {
      const p = new THREE.Vector3();
      this.bones.forEach((b, k) => {
        b.getWorldPosition(p).add(this.lift[k]);
        this.pointPos.set([p.x, p.y, p.z], 3 * k);
      });
      this.edges.forEach(([a, b], i) => {
        this.linePos.set(this.pointPos.subarray(3 * a, 3 * a + 3), 6 * i);
        this.linePos.set(this.pointPos.subarray(3 * b, 3 * b + 3), 6 * i + 3);
      });
      this.points.geometry.attributes.position.needsUpdate = true;
      this.lines.geometry.attributes.position.needsUpdate = true;
    }
    if (this.points) this.points.visible = state.toggles.features;
    if (this.lines) this.lines.visible = state.toggles.segments;
    this.applyHeat(frame);
  }

  applyHeat(frame) {
    if (!this.heatMaterial) return;
    const on = state.toggles.heatmap;
    const g = this.mesh.geometry;
    if (!on) {
      if (this.mesh.material !== this.baseMaterial) {
        this.mesh.material = this.baseMaterial;
        if (this.baseColour) g.setAttribute('color', this.baseColour);
        else g.deleteAttribute('color');
      }
      return;
    }
    const f = Math.min(frame, this.model.error.frames - 1);
    if (this.heatFrame !== f) {
      const n = this.model.error.vertices;
      const scale = this.model.error.unit_mm / data.error_scale_mm;
      const out = this.heatColour.array;
      const base = f * n;
      for (let v = 0; v < n; ++v) {
        const e = this.errors[base + v];
        if (e === this.model.error.not_evaluated) {
          out[3 * v] = GREY.r; out[3 * v + 1] = GREY.g; out[3 * v + 2] = GREY.b;
          continue;
        }
        const i = 3 * Math.min(LUT_SIZE - 1, Math.round(e * scale * (LUT_SIZE - 1)));
        out[3 * v] = LUT[i]; out[3 * v + 1] = LUT[i + 1]; out[3 * v + 2] = LUT[i + 2];
      }
      this.heatColour.needsUpdate = true;
      this.heatFrame = f;
    }
    if (this.mesh.material !== this.heatMaterial) {
      this.mesh.material = this.heatMaterial;
      g.setAttribute('color', this.heatColour);
    }
  }

  resize() {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (!w || !h) return false;
    const size = this.renderer.getSize(new THREE.Vector2());
    if (size.x === w && size.y === h) return false;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    return true;
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }
}

// ---- the player ------------------------------------------------------------------------

const views = [];
let playhead = 0;  // seconds
let dirty = true;
let syncing = false;

function period() { return state.frameCount / state.fps; }

function frameOf(t) { return Math.min(state.frameCount - 1, Math.floor(t * state.fps + 1e-6)); }

function updateCounter() {
  const f = state.frame;
  $('frame-counter').textContent = `${f + 1} / ${state.frameCount}`;
  $('frame-counter').dataset.frame = String(f);
  const names = views[0] ? views[0].frameNames : [];
  $('frame-name').textContent = names[f] || '';
  $('scrubber').value = String(f);
}

function setPlaying(on) {
  state.playing = on;
  $('play').textContent = on ? 'pause' : 'play';
  $('play').setAttribute('aria-pressed', on ? 'false' : 'true');
}

function linkCameras(source) {
  if (syncing) return;
  syncing = true;
  const offset = source.camera.position.clone().sub(source.controls.target);
  for (const v of views) {
    if (v === source) continue;
    const k = v.radius / source.radius;
    v.controls.target.copy(v.centre).add(source.controls.target.clone().sub(source.centre).multiplyScalar(k));
    v.camera.position.copy(v.controls.target).add(offset.clone().multiplyScalar(k));
    v.camera.up.copy(source.camera.up);
    v.controls.update();
  }
  syncing = false;
  dirty = true;
}

let last = null;
function tick(now) {
  const dt = last === null ? 0 : Math.min(0.25, (now - last) / 1000);
  last = now;
  let resized = false;
  for (const v of views) resized = v.resize() || resized;
  if (state.playing && state.frameCount > 0) {
    playhead = (playhead + dt * state.speed) % period();
    dirty = true;
  }
  if (dirty || resized) {
    const frame = frameOf(playhead);
    const t = Math.min(playhead, (state.frameCount - 1) / state.fps);
    for (const v of views) v.pose(t, frame);
    for (const v of views) v.render();
    state.renders += 1;
    if (frame !== state.frame || state.renders === 1) {
      state.frame = frame;
      updateCounter();
    }
    dirty = false;
  }
  requestAnimationFrame(tick);
}

function wireControls() {
  $('play').addEventListener('click', () => { setPlaying(!state.playing); dirty = true; });
  $('scrubber').max = String(Math.max(0, state.frameCount - 1));
  $('scrubber').addEventListener('input', (e) => {
    const f = Number(e.target.value);
    playhead = f / state.fps;
    state.frame = f;
    updateCounter();
    dirty = true;
  });
  $('speed').addEventListener('change', (e) => { state.speed = Number(e.target.value); });
  state.speed = Number($('speed').value);
  const hasOverlay = views.some((v) => v.bones);
  const hasHeat = views.some((v) => v.heatMaterial);
  for (const name of ['features', 'segments', 'heatmap']) {
    const box = $(`toggle-${name}`);
    const available = name === 'heatmap' ? hasHeat : hasOverlay;
    box.disabled = !available;
    box.checked = false;
    box.addEventListener('change', () => {
      state.toggles[name] = box.checked;
      if (name === 'heatmap') $('legend').hidden = !box.checked;
      dirty = true;
    });
  }
  $('legend-max').textContent = `${fmt(data.error_scale_mm)} mm and above`;
  if (!hasHeat) $('heatmap-note').textContent = 'no ground truth: no error heatmap';
  else {
    const without = views.filter((v) => !v.heatMaterial).map((v) => v.model.label);
    if (without.length) $('heatmap-note').textContent = `no ground truth for ${without.join(', ')}`;
  }
  document.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && !['INPUT', 'SELECT', 'BUTTON', 'TEXTAREA'].includes(document.activeElement.tagName)) {
      e.preventDefault();
      setPlaying(!state.playing);
      dirty = true;
    }
  });
  for (const v of views) v.controls.addEventListener('change', () => linkCameras(v));
}

async function startPlayer() {
  const models = Array.isArray(data.models) ? data.models : [];
  if (!models.length) {
    $('status').textContent = 'This report has no animation.';
    $('player').querySelectorAll('.controls, .hint').forEach((e) => { e.hidden = true; });
    state.ready = true;
    return;
  }
  const container = $('views');
  try {
    models.forEach((m, i) => views.push(new View(m, i, container)));
  } catch (e) {
    fail(`WebGL is not available in this browser (${e.message || e})`);
    return;
  }
  const loader = new GLTFLoader();
  await Promise.all(views.map((v) => v.load(loader)));
  state.frameCount = views[0].frameCount;
  state.fps = views[0].fps;
  const mismatch = views.filter((v) => v.frameCount !== state.frameCount);
  let status = `${views.length} models, ${state.frameCount} frames at ${fmt(state.fps)} fps`;
  if (mismatch.length) status += ` (${mismatch.map((v) => v.model.label).join(', ')}: other frame counts, clamped)`;
  state.models = views.map((v) => ({
    label: v.model.label, frames: v.frameCount, eightInfluences: v.eight, overlays: !!v.bones,
    heatmap: !!v.heatMaterial, ...(v.mesh.userData.facerigSkin || {}),
  }));
  wireControls();
  setPlaying(true);
  updateCounter();
  // Ready once the first frame is on screen.
  await new Promise((resolve) => {
    requestAnimationFrame((now) => { tick(now); resolve(); });
  });
  $('status').textContent = status;
  state.loadMs = Math.round(performance.now());
  state.ready = true;
}

function main() {
  const report = data.report && typeof data.report === 'object' ? data.report : {};
  const stages = renderStages(report);
  renderHeader(report, stages);
  renderPreviews(Array.isArray(data.previews) ? data.previews : []);
  return startPlayer();
}

main().catch((e) => fail(e && e.message ? e.message : String(e)));
