// synhand view: the page. Everything it shows comes from the server's session (the config's
// real pipeline, stepped in the synhand process); this file only draws and sends the controls.
// Frames: each hand in its own base frame (metres, z up), the source on the left, the target on
// the right; the object and contacts in the target's frame.
import * as THREE from 'three';
import { OrbitControls } from '/vendor/three/OrbitControls.js';
import { STLLoader } from '/vendor/three/STLLoader.js';
import { OBJLoader } from '/vendor/three/OBJLoader.js';

const $ = (id) => document.getElementById(id);
const fmt = (v) => (Math.abs(v) < 1e-12 ? '0' : v.toFixed(4));

// What the test and a user's scripts can read: the last state, latencies (ms) from a slider's
// input event to the joint table showing its result, and whether the scene is up.
window.synhand = { ready: false, state: null, scene: null, latencies: [], breakdown: [], errors: [], meshesLoaded: 0 };

// ---------------------------------------------------------------- 3-D scene
const canvas = $('view');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
const scene3 = new THREE.Scene();
scene3.background = new THREE.Color(0xf4f5f7);
const camera = new THREE.PerspectiveCamera(40, 1, 0.001, 50);
camera.up.set(0, 0, 1);
const controls = new OrbitControls(camera, canvas);
scene3.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(1, -1, 2);
scene3.add(sun);

const materials = {
  source: new THREE.MeshStandardMaterial({ color: 0xc9a27e, roughness: 0.6 }),
  target: new THREE.MeshStandardMaterial({ color: 0x7f9cbf, roughness: 0.5, metalness: 0.2 }),
  point: new THREE.MeshStandardMaterial({ color: 0xd02020 }),
  sphere: new THREE.MeshBasicMaterial({ color: 0x2060e0, wireframe: true, transparent: true, opacity: 0.35 }),
  object: new THREE.MeshStandardMaterial({ color: 0x909090, transparent: true, opacity: 0.45 }),
  contact: new THREE.MeshStandardMaterial({ color: 0xf0c000 }),
  cone: new THREE.MeshStandardMaterial({ color: 0xf0c000, transparent: true, opacity: 0.45, side: THREE.DoubleSide }),
};
const boneMaterial = new THREE.LineBasicMaterial({ color: 0x444444 });
const unitSphere = new THREE.SphereGeometry(1, 16, 12);
const unitCylinder = new THREE.CylinderGeometry(1, 1, 1, 16, 1, true);
const Y = new THREE.Vector3(0, 1, 0);

// One hand: a group holding capsules (cylinder + two end spheres each), bones and points.
class HandView {
  constructor(material) {
    this.group = new THREE.Group();
    this.material = material;
    this.pieces = [];
    this.points = [];
    this.bones = new THREE.LineSegments(new THREE.BufferGeometry(), boneMaterial);
    this.group.add(this.bones);
    this.palm = new THREE.Mesh(new THREE.BufferGeometry(), material.clone());
    this.palm.material.side = THREE.DoubleSide;
    this.palm.material.transparent = true;
    this.palm.material.opacity = 0.7;
    this.group.add(this.palm);
    this.sphere = new THREE.Mesh(unitSphere, materials.sphere);
    this.sphere.visible = false;
    this.group.add(this.sphere);
    scene3.add(this.group);
  }
  update(geometry) {
    if (!geometry) return;
    const caps = geometry.capsules;
    while (this.pieces.length < caps.length) {
      const p = {
        body: new THREE.Mesh(unitCylinder, this.material),
        a: new THREE.Mesh(unitSphere, this.material),
        b: new THREE.Mesh(unitSphere, this.material),
      };
      this.group.add(p.body, p.a, p.b);
      this.pieces.push(p);
    }
    this.pieces.forEach((p, i) => {
      const on = i < caps.length;
      p.body.visible = p.a.visible = p.b.visible = on;
      if (!on) return;
      const [ax, ay, az, bx, by, bz, r] = caps[i];
      const a = new THREE.Vector3(ax, ay, az), b = new THREE.Vector3(bx, by, bz);
      const d = b.clone().sub(a);
      const len = d.length();
      p.body.position.copy(a).addScaledVector(d, 0.5);
      p.body.scale.set(r, Math.max(len, 1e-6), r);
      if (len > 1e-9) p.body.quaternion.setFromUnitVectors(Y, d.normalize());
      p.a.position.copy(a); p.a.scale.setScalar(r);
      p.b.position.set(bx, by, bz); p.b.scale.setScalar(r);
    });
    // The palm polygon as a fan from its centroid.
    const pp = geometry.palm || [];
    this.palm.visible = pp.length >= 3;
    if (this.palm.visible) {
      const c = pp.reduce((a, p) => [a[0] + p[0] / pp.length, a[1] + p[1] / pp.length, a[2] + p[2] / pp.length], [0, 0, 0]);
      const tri = [];
      pp.forEach((p, i) => tri.push(...c, ...p, ...pp[(i + 1) % pp.length]));
      this.palm.geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(tri), 3));
      this.palm.geometry.computeVertexNormals();
      this.palm.geometry.computeBoundingSphere();
    }
    const bones = new Float32Array(geometry.bones.flat());
    this.bones.geometry.setAttribute('position', new THREE.BufferAttribute(bones, 3));
    this.bones.geometry.computeBoundingSphere();
    while (this.points.length < geometry.points.length) {
      const m = new THREE.Mesh(unitSphere, materials.point);
      m.scale.setScalar(0.004);
      this.group.add(m);
      this.points.push(m);
    }
    this.points.forEach((m, i) => {
      m.visible = i < geometry.points.length;
      if (m.visible) m.position.fromArray(geometry.points[i].p);
    });
  }
  // The model's link meshes (URDF visuals that exist on disk), loaded once; drawn in place of
  // the capsules while "meshes" is on.
  loadMeshes(list, material) {
    // Both sides: URDF meshes' winding is not always consistent.
    material = material.clone();
    material.side = THREE.DoubleSide;
    this.meshes = list.map((m) => {
      const holder = new THREE.Group();
      holder.matrixAutoUpdate = false;
      holder.visible = false;
      this.group.add(holder);
      const done = (obj) => {
        obj.scale.set(...m.scale);
        obj.traverse((o) => { if (o.isMesh) o.material = material; });
        holder.add(obj);
        window.synhand.meshesLoaded += 1;
        redraw();
      };
      const fail = (e) => { window.synhand.errors.push(`mesh ${m.url}: ${e}`); };
      // STL files often carry zero facet normals: shade by the geometry's own.
      if (m.format === 'stl') new STLLoader().load(m.url, (g) => { g.computeVertexNormals(); done(new THREE.Mesh(g, material)); }, undefined, fail);
      else new OBJLoader().load(m.url, done, undefined, fail);
      return holder;
    });
  }
  placeMeshes(poses, on) {
    (this.meshes || []).forEach((h, i) => {
      const p = poses && poses[i];
      h.visible = on && !!p;
      if (p) h.matrix.fromArray(p);
    });
    if (on && this.meshes && this.meshes.length) {
      this.pieces.forEach((p) => { p.body.visible = p.a.visible = p.b.visible = false; });
    }
  }
  showSphere(s) {
    this.sphere.visible = !!s;
    if (s) {
      this.sphere.position.fromArray(s.center);
      this.sphere.scale.setScalar(s.radius);
    }
  }
  // The bounds of what is shown (hidden meshes, such as an unused sphere, do not count).
  box() {
    const b = new THREE.Box3();
    this.group.updateWorldMatrix(true, true);
    this.group.traverseVisible((o) => { if (o.isMesh || o.isLineSegments) b.expandByObject(o, true); });
    return b;
  }
}

const hands = { source: new HandView(materials.source), target: new HandView(materials.target) };
const contactGroup = new THREE.Group();
hands.target.group.add(contactGroup);

function objectMesh(o) {
  const s = o.shape;
  let g;
  if (s.shape === 'sphere') g = new THREE.SphereGeometry(s.radius, 32, 24);
  else if (s.shape === 'cylinder') g = new THREE.CylinderGeometry(s.radius, s.radius, s.height, 40).rotateX(Math.PI / 2);
  else g = new THREE.BoxGeometry(...s.size);
  const m = new THREE.Mesh(g, materials.object);
  m.matrixAutoUpdate = false;
  m.matrix.fromArray(o.pose);
  return m;
}

// Contacts: a dot at the contact point and the friction cone of half-angle atan(mu) about the
// normal, drawn outside the object (apex at the contact, opening away from it), 15 mm high.
function showContacts(contacts, mu) {
  contactGroup.clear();
  const h = 0.015, r = h * mu;
  for (const c of contacts || []) {
    const p = new THREE.Vector3(...c.point);
    const out = new THREE.Vector3(...c.normal).negate().normalize();
    const dot = new THREE.Mesh(unitSphere, materials.contact);
    dot.scale.setScalar(0.0025);
    dot.position.copy(p);
    const cone = new THREE.Mesh(new THREE.ConeGeometry(r, h, 20, 1, true), materials.cone);
    // ConeGeometry's apex is at +y: turn it to point at the contact, the base outward.
    cone.quaternion.setFromUnitVectors(Y, out.clone().negate());
    cone.position.copy(p).addScaledVector(out, h / 2);
    contactGroup.add(dot, cone);
  }
}

function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
  }
}

// Drawn on demand (a state arrived, the camera moved, the window resized), not every frame: on
// a software renderer a frame costs the page's main thread tens of milliseconds.
let drawQueued = false;
function redraw() {
  if (drawQueued) return;
  drawQueued = true;
  requestAnimationFrame(() => {
    drawQueued = false;
    resize();
    renderer.render(scene3, camera);
  });
}
controls.addEventListener('change', redraw);
window.addEventListener('resize', redraw);

// Lays the two hands side by side (x), centred, and frames them.
let framed = false;
function frame() {
  const bs = hands.source.box(), bt = hands.target.box();
  if (bs.isEmpty() || bt.isEmpty()) return;
  const ss = bs.getSize(new THREE.Vector3()), st = bt.getSize(new THREE.Vector3());
  const gap = 0.25 * Math.max(ss.length(), st.length());
  const cs = bs.getCenter(new THREE.Vector3()), ct = bt.getCenter(new THREE.Vector3());
  // Centred as a pair, whatever their sizes.
  const shift = (ss.x - st.x) / 2;
  hands.source.group.position.set(-cs.x - ss.x / 2 - gap / 2 + shift, -cs.y, -cs.z);
  hands.target.group.position.set(-ct.x + st.x / 2 + gap / 2 + shift, -ct.y, -ct.z);
  const span = ss.x + st.x + gap;
  const dist = 0.62 * Math.max(span, ss.z, st.z) / Math.tan((camera.fov * Math.PI) / 360);
  camera.position.set(0, -dist, 0.45 * dist);
  controls.target.set(0, 0, 0);
  controls.update();
  framed = true;
}

// ---------------------------------------------------------------- session
let scene = null;
let ws = null;
let nextId = 1;
let inFlight = null;      // {id, t0, kind}
let pending = null;       // the newest slider values not yet sent
let pendingT0 = 0;
// Whether a request is out or a slider value waits to be sent (tests wait for this to clear).
window.synhandBusy = () => inFlight !== null || pending !== null;

function send(msg, t0) {
  msg.id = nextId++;
  inFlight = { id: msg.id, t0, kind: msg.type };
  ws.send(JSON.stringify(msg));
}

function sliderValues() {
  return scene.inputs.map((_, i) => Number($(`slider-${i}`).value));
}

function onSlider(ev) {
  // The event's own time stamp (same clock as performance.now()): latency counts from the input.
  const t0 = ev.timeStamp || performance.now();
  const i = Number(ev.target.dataset.index);
  $(`slider-value-${i}`).textContent = fmt(Number(ev.target.value));
  if (inFlight) { pending = sliderValues(); pendingT0 = t0; return; }
  send({ type: 'input', values: sliderValues() }, t0);
}

function buildControls(sc) {
  $('config').textContent = `config: ${sc.config}`;
  $('pipeline').textContent = `${sc.method} on ${sc.source.name} → ${sc.mapping} → ${sc.target.name}`;
  $('source-name').textContent = sc.source.name;
  $('target-name').textContent = sc.target.name;
  $('caption-source').textContent = `source: ${sc.source.name}`;
  $('caption-target').textContent = `target: ${sc.target.name}`;
  const box = $('sliders');
  box.innerHTML = '';
  sc.inputs.forEach((inp, i) => {
    const div = document.createElement('div');
    div.className = 'slider';
    const range = inp.bounded ? `[${fmt(inp.lo)}, ${fmt(inp.hi)}]` : `[${fmt(inp.lo)}, ${fmt(inp.hi)}] (library span; unbounded)`;
    div.innerHTML = `<label for="slider-${i}"><span>${inp.name} <span class="small">${range}</span></span><span id="slider-value-${i}"></span></label>`;
    const s = document.createElement('input');
    Object.assign(s, { type: 'range', id: `slider-${i}`, min: inp.lo, max: inp.hi, step: 'any' });
    s.dataset.index = i;
    s.setAttribute('aria-label', inp.name);
    s.addEventListener('input', onSlider);
    div.appendChild(s);
    box.appendChild(div);
  });
  const menu = $('grasp-menu');
  for (const g of sc.grasps) {
    const o = document.createElement('option');
    o.value = o.textContent = g;
    menu.appendChild(o);
  }
  menu.disabled = sc.grasps.length === 0;
  menu.onchange = () => { if (menu.value) send({ type: 'grasp', name: menu.value }, performance.now()); };
  $('reset').onclick = () => send({ type: 'reset' }, performance.now());
  if (sc.object) hands.target.group.add(objectMesh(sc.object));
  const anyMeshes = sc.source.meshes.length + sc.target.meshes.length > 0;
  $('meshes-row').hidden = !anyMeshes;
  if (anyMeshes) {
    hands.source.loadMeshes(sc.source.meshes, materials.source);
    hands.target.loadMeshes(sc.target.meshes, materials.target);
    $('meshes').onchange = () => { if (window.synhand.state) applyState(window.synhand.state); };
  }
  if (sc.live) {
    $('live').hidden = false;
    let poll = null;
    $('follow').onchange = () => {
      const on = $('follow').checked;
      document.querySelectorAll('#sliders input, #grasp-menu, #reset').forEach((e) => { e.disabled = on; });
      if (on) poll = setInterval(() => { if (!inFlight) send({ type: 'live' }, performance.now()); }, 40);
      else { clearInterval(poll); poll = null; }
    };
  }
  if (sc.program) {
    $('program').hidden = false;
    $('program-name').textContent = sc.program.name;
    const tl = $('timeline');
    tl.max = sc.program.samples - 1;
    tl.oninput = () => { if (!inFlight) send({ type: 'frame', index: Number(tl.value) }, performance.now()); };
    let timer = null;
    $('play').onclick = () => {
      if (timer) { clearInterval(timer); timer = null; $('play').textContent = 'Play'; return; }
      $('play').textContent = 'Pause';
      const stride = Math.max(1, Math.round(sc.program.samples / 300));
      timer = setInterval(() => {
        if (inFlight) return;
        const next = (Number(tl.value) + stride) % sc.program.samples;
        tl.value = next;
        send({ type: 'frame', index: next }, performance.now());
      }, 33);
    };
  }
}

function fillJoints(tbody, actuators, q, flags) {
  tbody.innerHTML = '';
  actuators.forEach((a, i) => {
    const tr = document.createElement('tr');
    tr.dataset.name = a.name;
    tr.dataset.value = String(q[i]);
    const f = flags ? flags[i] : '';
    if (f) tr.className = f;
    tr.innerHTML = `<td>${a.name}</td><td class="v">${fmt(q[i])}</td><td class="small">[${fmt(a.limits[0])}, ${fmt(a.limits[1])}]</td><td class="small">${f}</td>`;
    tbody.appendChild(tr);
  });
}

function applyState(st) {
  window.synhand.state = st;
  if (st.mode === 'live') {
    $('live-status').textContent = st.target
      ? `node ${st.node_mode || '?'} · command ${st.command_seq} (input ${st.command_input_seq})`
      : 'waiting for the node\'s first command…';
    if (!st.target || !st.source) return;
  }
  hands.source.update(st.source.geometry);
  hands.target.update(st.target.geometry);
  const meshesOn = $('meshes').checked;
  hands.source.placeMeshes(st.source.mesh_poses, meshesOn);
  hands.target.placeMeshes(st.target.mesh_poses, meshesOn);
  const ms = st.mapping_state;
  hands.source.showSphere(ms && ms.human);
  hands.target.showSphere(ms && ms.robot);
  showContacts(st.target.contacts, scene.friction);
  fillJoints($('target-joints').tBodies[0], scene.target.actuators, st.target.q, st.target.flags);
  fillJoints($('source-joints').tBodies[0], scene.source.actuators, st.source.q, null);
  if (st.mode === 'pipeline') {
    st.input.forEach((v, i) => {
      $(`slider-${i}`).value = v;
      $(`slider-value-${i}`).textContent = fmt(v);
    });
    $('steps').textContent = st.steps;
    document.body.dataset.steps = st.steps;
    $('grasp-menu').value = st.grasp && scene.grasps.includes(st.grasp) ? st.grasp : '';
  } else if (st.mode === 'program') {
    $('program-step').textContent = `sample ${st.frame}: step ${st.program_step.step} (${st.program_step.kind}) ${st.program_step.label}`;
  }
  if (!framed) frame();
  redraw();
}

function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onmessage = (ev) => {
    const tRecv = performance.now();
    const msg = JSON.parse(ev.data);
    if (msg.type === 'scene') {
      scene = msg;
      window.synhand.scene = msg;
      buildControls(msg);
      return;
    }
    if (msg.type === 'error') {
      $('error').textContent = msg.message;
      window.synhand.errors.push(msg.message);
    } else {
      $('error').textContent = '';
      applyState(msg);
    }
    document.body.dataset.stateId = String(msg.id ?? 0);
    if (inFlight && msg.id === inFlight.id) {
      if (inFlight.kind === 'input') {
        const now = performance.now();
        window.synhand.latencies.push(now - inFlight.t0);
        window.synhand.breakdown.push({ server: msg.server_ms, wire: tRecv - inFlight.t0 - (msg.server_ms || 0), page: now - tRecv });
      }
      inFlight = null;
      if (pending) {
        const v = pending; pending = null;
        send({ type: 'input', values: v }, pendingT0);
      }
    }
    if (!window.synhand.ready && msg.type === 'state') {
      window.synhand.ready = true;
      document.body.dataset.ready = 'true';
    }
  };
  ws.onclose = () => { $('error').textContent = 'the synhand process closed the connection'; };
}

connect();
