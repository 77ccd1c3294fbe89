// The change viewer: draws an environment's latest tour (points from /api/points) and its change report
// (/api/report) in three.js, z up, metres; hovering a box names its object, the search box asks the server
// where objects of a label are (/api/query), the timeline lists the environment's tours (/api/tours).
// For tests, document.body.dataset says when the page is drawn (ready = "1"), how long drawing the points
// and boxes took (renderMs) and when the first picture was there, ms after navigation (firstRenderAt); each
// legend row carries data-state and data-count.
import * as THREE from 'three';
import { OrbitControls } from '/OrbitControls.js';

// The colours of the CLI's change picture (client/change_picture.cc, StateColor).
const kStateColors = {
  added: 0xe62828, removed: 0xff9600, moved: 0x28be28, unchanged: 0x1450c8, unobserved: 0x808080,
};
const kStates = Object.keys(kStateColors);

const view = document.getElementById('view');
const tooltip = document.getElementById('tooltip');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x111111);
const camera = new THREE.PerspectiveCamera(50, 1, 0.05, 500);
camera.up.set(0, 0, 1);
const controls = new OrbitControls(camera, renderer.domElement);
let content = new THREE.Group();
scene.add(content);
let pickables = [];

function resize() {
  const { clientWidth: w, clientHeight: h } = view;
  renderer.setSize(w, h);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);

function render() {
  renderer.render(scene, camera);
}
controls.addEventListener('change', render);

// The response of `url`: the one index.html started early when it has one not yet taken, else a new fetch.
function request(url) {
  const early = window.smnetEarly && window.smnetEarly[url];
  if (!early) return fetch(url);
  delete window.smnetEarly[url];
  return early;
}

async function getJson(url) {
  const response = await request(url);
  const body = await response.json();
  if (!response.ok) throw new Error(body.error || `${url}: HTTP ${response.status}`);
  return body;
}

// The points of /api/points: "SMPT", uint32 n, n x 3 float32, n x 3 uint8.
function parsePoints(buffer) {
  const view = new DataView(buffer);
  const magic = String.fromCharCode(...new Uint8Array(buffer, 0, 4));
  if (magic !== 'SMPT') throw new Error('/api/points: not an SMPT buffer');
  const n = view.getUint32(4, true);
  if (buffer.byteLength !== 8 + 15 * n) throw new Error(`/api/points: ${buffer.byteLength} bytes for ${n} points`);
  // Views on the buffer, no copies: the positions start at byte 8, aligned for float32.
  return { n, positions: new Float32Array(buffer, 8, 3 * n), colors: new Uint8Array(buffer, 8 + 12 * n, 3 * n) };
}

// A yawed box's 12 edges as line segments, and an invisible mesh to pick it with.
function boxObjects(box, color, object) {
  const [sx, sy, sz] = box.size;
  const geometry = new THREE.BoxGeometry(sx, sy, sz);
  const edges = new THREE.LineSegments(new THREE.EdgesGeometry(geometry), new THREE.LineBasicMaterial({ color }));
  const pick = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({ visible: false }));
  for (const o of [edges, pick]) {
    o.position.set(...box.center);
    o.rotation.z = box.yaw;
  }
  pick.userData.object = object;
  edges.userData.object = object;
  return [edges, pick];
}

function drawReport(report, points) {
  scene.remove(content);
  content = new THREE.Group();
  pickables = [];
  if (points && points.n > 0) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(points.positions, 3));
    geometry.setAttribute('color', new THREE.BufferAttribute(points.colors, 3, true));  // uint8, normalised
    content.add(new THREE.Points(geometry, new THREE.PointsMaterial({ size: 0.03, vertexColors: true })));
  }
  const counts = Object.fromEntries(kStates.map((s) => [s, 0]));
  for (const object of report.objects) {
    counts[object.state] += 1;
    const color = kStateColors[object.state];
    const box = object.after || object.before;
    const [edges, pick] = boxObjects(box, color, object);
    content.add(edges, pick);
    pickables.push(pick);
    if (object.state === 'moved' && object.before && object.after) {
      const from = new THREE.Vector3(...object.before.center);
      const to = new THREE.Vector3(...object.after.center);
      const length = from.distanceTo(to);
      if (length > 1e-3) {
        content.add(new THREE.ArrowHelper(to.clone().sub(from).normalize(), from, length, color, 0.2, 0.1));
        content.add(boxObjects(object.before, 0x555555, object)[0]);
      }
    }
  }
  scene.add(content);
  // Frame everything from above and to the south.
  const bounds = new THREE.Box3().setFromObject(content);
  const centre = bounds.getCenter(new THREE.Vector3());
  const extent = Math.max(bounds.getSize(new THREE.Vector3()).length(), 2);
  controls.target.copy(centre);
  camera.position.set(centre.x, centre.y - 0.7 * extent, centre.z + 0.7 * extent);
  controls.update();
  const legend = document.getElementById('legend');
  legend.replaceChildren(...kStates.map((state) => {
    const row = document.createElement('div');
    row.dataset.state = state;
    row.dataset.count = String(counts[state]);
    row.innerHTML = `<span class="swatch" style="background:#${kStateColors[state].toString(16).padStart(6, '0')}"></span>${state}: ${counts[state]}`;
    return row;
  }));
  document.getElementById('summary').textContent =
    `${report.tour_a || '(first tour)'} → ${report.tour_b}, ${report.objects.length} objects` +
    (report.tour_a && !report.aligned ? ', tours not aligned' : '') + (points ? `, ${points.n.toLocaleString()} points` : '');
}

function describe(object) {
  const box = object.after || object.before;
  const at = box.center.map((v) => v.toFixed(2)).join(', ');
  return `#${object.uid} ${object.label}\n${object.state}, confidence ${object.confidence.toFixed(2)}\nat (${at}) m`;
}

const raycaster = new THREE.Raycaster();
renderer.domElement.addEventListener('pointermove', (event) => {
  const rect = renderer.domElement.getBoundingClientRect();
  const pointer = new THREE.Vector2(((event.clientX - rect.left) / rect.width) * 2 - 1,
                                    -((event.clientY - rect.top) / rect.height) * 2 + 1);
  raycaster.setFromCamera(pointer, camera);
  const hit = raycaster.intersectObjects(pickables, false)[0];
  tooltip.style.display = hit ? 'block' : 'none';
  if (hit) {
    tooltip.textContent = describe(hit.object.userData.object);
    tooltip.style.left = `${event.clientX - rect.left + 12}px`;
    tooltip.style.top = `${event.clientY - rect.top + 12}px`;
  }
});

async function showTours(env) {
  const { tours } = await getJson(`/api/tours?env=${encodeURIComponent(env)}`);
  document.getElementById('tours').replaceChildren(...tours.map((t) => {
    const row = document.createElement('div');
    row.dataset.tour = t.tour;
    row.textContent = `${t.order}. ${t.tour}: ${t.state}${t.reason ? ` (${t.reason})` : ''} — ` +
      new Date(t.committed_ns / 1e6).toLocaleString();
    return row;
  }));
}

document.getElementById('search').addEventListener('submit', async (event) => {
  event.preventDefault();
  const env = document.getElementById('environment').value;
  const label = document.getElementById('label').value.trim();
  const results = document.getElementById('results');
  if (!label) return;
  try {
    const reply = await getJson(`/api/query?env=${encodeURIComponent(env)}&label=${encodeURIComponent(label)}`);
    if (!reply.ok) throw new Error(reply.error);
    results.replaceChildren(...reply.objects.map((o) => {
      const row = document.createElement('div');
      row.dataset.uid = String(o.uid);
      row.dataset.state = o.state;
      const now = o.now.center.map((v) => v.toFixed(2)).join(', ');
      const was = o.was ? `, was (${o.was.center.map((v) => v.toFixed(2)).join(', ')}) in ${o.was_tour}` : '';
      const gone = o.present || o.state === 'removed' ? '' : ' (gone)';
      row.textContent = `#${o.uid} ${o.state}${gone}: (${now}) in ${o.now_tour}${was}`;
      row.addEventListener('click', () => {
        controls.target.set(...o.now.center);
        controls.update();
      });
      return row;
    }));
    if (reply.objects.length === 0) results.textContent = `no ${label} in ${env}`;
  } catch (error) {
    results.textContent = error.message;
  }
  document.body.dataset.searched = '1';
});

async function showEnvironment(env) {
  const status = document.getElementById('status');
  status.textContent = '';
  delete document.body.dataset.ready;
  try {
    const [report, buffer] = await Promise.all([
      getJson(`/api/report?env=${encodeURIComponent(env)}`),
      request(`/api/points?env=${encodeURIComponent(env)}`).then((r) => (r.ok ? r.arrayBuffer() : null)),
    ]);
    const start = performance.now();
    drawReport(report, buffer ? parsePoints(buffer) : null);
    render();
    document.body.dataset.renderMs = (performance.now() - start).toFixed(1);
    // Since the page was asked for: what a user waits for the first picture.
    if (!document.body.dataset.firstRenderAt) document.body.dataset.firstRenderAt = performance.now().toFixed(0);
    await showTours(env);
  } catch (error) {
    status.textContent = error.message;
  }
  document.body.dataset.ready = '1';
}

async function main() {
  resize();
  const select = document.getElementById('environment');
  const { environments } = await getJson('/api/environments');
  select.replaceChildren(...environments.map((name) => new Option(name, name)));
  const wanted = new URLSearchParams(window.location.search).get('env');
  if (wanted && environments.includes(wanted)) select.value = wanted;
  select.addEventListener('change', () => showEnvironment(select.value));
  if (environments.length === 0) {
    document.getElementById('status').textContent = 'no environment yet';
    document.body.dataset.ready = '1';
    return;
  }
  await showEnvironment(select.value);
}

main();
