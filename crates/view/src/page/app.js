// prism view: the thin client. The server renders; this page shows frames, turns mouse and
// keys into camera poses, and sends settings. Messages: see the README's `prism view`.
'use strict';

const $ = (id) => document.getElementById(id);
const canvas = $('view');
const ctx = canvas.getContext('2d');
const token = new URLSearchParams(location.search).get('token');
const wsUrl = `ws://${location.host}/ws` + (token ? `?token=${encodeURIComponent(token)}` : '');

// What tests and curious users can read: window.prism.
const state = {
  socket: null, hello: null, settings: null, pose: null, header: null,
  frames: 0, previews: 0, errors: [], frameTimes: [], lastSave: null,
};
window.prism = state;

// ---- vectors ----
const add = (a, b) => a.map((v, i) => v + b[i]);
const sub = (a, b) => a.map((v, i) => v - b[i]);
const mul = (a, s) => a.map((v) => v * s);
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const len = (a) => Math.sqrt(dot(a, a));
const norm = (a) => mul(a, 1 / (len(a) || 1));
// Rodrigues: v turned by angle about the unit axis k.
function rotate(v, k, angle) {
  const c = Math.cos(angle), s = Math.sin(angle);
  return add(add(mul(v, c), mul(cross(k, v), s)), mul(k, dot(k, v) * (1 - c)));
}

// ---- the socket ----
function send(msg) {
  if (state.socket && state.socket.readyState === WebSocket.OPEN) state.socket.send(JSON.stringify(msg));
}
state.send = send;

function connect() {
  const ws = new WebSocket(wsUrl);
  ws.binaryType = 'arraybuffer';
  state.socket = ws;
  ws.onopen = () => setStatus('connected, waiting for the first frame');
  ws.onclose = () => { setStatus('disconnected: reload to reconnect'); };
  ws.onmessage = (ev) => {
    if (typeof ev.data === 'string') return onText(JSON.parse(ev.data));
    onBinary(ev.data);
  };
}

function onText(m) {
  if (m.type === 'hello') {
    state.hello = m;
    state.pose = m.camera;
    $('scene').textContent = `${m.scene} · ${m.triangles.toLocaleString()} triangles`;
    const sel = $('method');
    sel.innerHTML = '';
    for (const name of m.methods) sel.add(new Option(name, name));
    showSettings(m.settings);
    showCamera(m.camera);
    $('play').classList.toggle('hidden', !(m.path && m.path.length > 1));
    $('transfer').classList.toggle('hidden', !m.volume);
    $('save_transfer').classList.toggle('hidden', !m.volume);
    $('shading').parentElement.classList.toggle('hidden', !!m.volume);
    $('spp').parentElement.classList.toggle('hidden', !!m.volume);
    $('max_depth').parentElement.classList.toggle('hidden', !!m.volume);
    if (m.volume) {
      state.tf = { ...m.volume, opacity: m.volume.opacity.map((p) => [p[0], p[1]]), colors: m.volume.colors.map((p) => [p[0], [...p[1]]]) };
      drawTransfer();
      const [lo, hi] = m.volume.range;
      Object.assign($('iso'), { min: lo, max: hi, step: (hi - lo) / 1000 || 'any' });
    }
  } else if (m.type === 'saved') {
    state.lastSaved = m;
    download(new Blob([m.text], { type: 'text/plain' }), m.name);
  } else if (m.type === 'error') {
    state.errors.push(m.message);
    $('error').textContent = m.message;
  }
}

// A binary message: u32 LE header length, JSON header, image bytes.
async function onBinary(buf) {
  const n = new DataView(buf).getUint32(0, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
  const image = new Uint8Array(buf, 4 + n);
  if (header.kind === 'status') return setStatus(header.message);
  const type = header.format === 'png' ? 'image/png' : 'image/jpeg';
  if (header.kind === 'save') {
    const ext = header.format === 'exr' ? 'exr' : 'png';
    return download(new Blob([image], { type: ext === 'exr' ? 'image/x-exr' : 'image/png' }), `${(state.hello && state.hello.scene) || 'prism'}.${ext}`);
  }
  const bitmap = await createImageBitmap(new Blob([image], { type }));
  const s = header.settings;
  if (canvas.width !== s.width || canvas.height !== s.height) {
    canvas.width = s.width; canvas.height = s.height;
  }
  // A preview is smaller: drawn scaled up to the frame.
  ctx.imageSmoothingEnabled = true;
  ctx.drawImage(bitmap, 0, 0, canvas.width, canvas.height);
  bitmap.close();
  state.header = header;
  state.frames += 1;
  if (header.preview) state.previews += 1;
  const now = performance.now();
  state.frameTimes.push(now);
  while (state.frameTimes.length > 1 && now - state.frameTimes[0] > 2000) state.frameTimes.shift();
  if (!dragging && !flying()) showSettings(s);
  showStats(header);
}

function download(blob, name) {
  state.lastSave = blob;
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

function setStatus(t) { $('status').textContent = t; }

// ---- statistics ----
function fmt(x, digits = 0) {
  if (x === undefined || x === null) return '';
  return Number(x).toLocaleString(undefined, { maximumFractionDigits: digits, minimumFractionDigits: digits });
}

function fps() {
  const t = state.frameTimes;
  if (t.length < 2) return 0;
  return (t.length - 1) / ((t[t.length - 1] - t[0]) / 1000);
}

function showStats(h) {
  const st = h.stats || {};
  const rows = [
    ['method', h.method + (h.preview ? ' (preview)' : '')],
    ['frame', `${h.width} × ${h.height}`],
    ['render ms', fmt(h.render_ms, 1)],
    ['encode ms', fmt(h.encode_ms, 1)],
    ['fps', fmt(fps(), 1)],
    ['frame bytes', fmt(h.bytes)],
  ];
  if (st.kind === 'trace') {
    rows.push(['spp', `${fmt(st.spp)} / ${fmt(st.target_spp)}`]);
    rows.push(['rays', fmt(st.rays.total)]);
    rows.push(['primary / shadow', `${fmt(st.rays.primary)} / ${fmt(st.rays.shadow)}`]);
    rows.push(['reflection / refraction', `${fmt(st.rays.reflection)} / ${fmt(st.rays.refraction)}`]);
    rows.push(['deepest ray', fmt(st.rays.max_depth)]);
    rows.push(['Mrays/s', fmt(st.mrays_per_s, 2)]);
  } else if (st.kind === 'raster') {
    rows.push(['world triangles', fmt(st.world_triangles)]);
    rows.push(['objects drawn', fmt(st.objects_drawn)]);
    rows.push(['triangles submitted', fmt(st.triangles_submitted)]);
    rows.push(['triangles set up', fmt(st.triangles_drawn)]);
    rows.push(['fragments', fmt(st.fragments)]);
    rows.push(['hierarchy nodes', fmt(st.nodes_visited)]);
    if (st.cells) rows.push([`hierarchy cells at depth ${st.cells.depth}`, fmt(st.cells.boxes)]);
    if (st.god) {
      rows.push(['god view: drawn', fmt(st.god.drawn)]);
      for (const [name, n] of Object.entries(st.god.culled_by)) rows.push([`god view: ${name}`, fmt(n)]);
    }
  } else if (st.kind === 'volume') {
    rows.push(['rays', fmt(st.rays)]);
    rows.push(['samples', fmt(st.samples)]);
    rows.push(['skipped (empty space)', fmt(st.skipped_empty)]);
    rows.push(['skipped (early termination)', fmt(st.skipped_early)]);
    rows.push(['transfer function', st.transfer]);
  } else if (st.kind === 'radiosity') {
    rows.push(['elements / patches', `${fmt(st.elements)} / ${fmt(st.patches)}`]);
    rows.push(['patch / element size', `${fmt(st.patch_size, 4)} / ${fmt(st.element_size, 4)}`]);
    for (const id of ['patch_size', 'element_size']) $(id).placeholder = fmt(st[id], 4);
    rows.push(['adaptive splits', st.refined.length ? st.refined.map((n) => fmt(n)).join(' + ') : 'none']);
    rows.push(['shots', fmt(st.shots)]);
    rows.push(['shown', st.step ? `after ${fmt(st.step_shots)} shots` : 'solution']);
    rows.push(['energy shot', `${fmt(100 * st.step_shot_fraction, 2)} %`]);
    rows.push(['emitted W', fmt(st.energy.emitted_w, 3)]);
    rows.push(['absorbed / unshot / lost', [st.energy.absorbed, st.energy.unshot, st.energy.lost].map((x) => `${fmt(100 * x, 1)} %`).join(' / ')]);
    rows.push(['form factors ms', fmt(st.form_factor_ms, 0)]);
    rows.push(['solve ms', fmt(st.solve_ms, 0)]);
    rows.push(['mesh triangles', fmt(st.mesh_triangles)]);
    if (st.wireframe_lines) rows.push(['wireframe lines', fmt(st.wireframe_lines)]);
    const step = $('step');
    step.max = st.steps.length;
    $('step_out').textContent = st.step ? `${fmt(st.step_shots)} shots` : 'solution';
    state.radiosity = st;
  } else if (st.kind === 'radiosity_solving') {
    rows.push(['solving', `${fmt(st.shots)} shots · ${fmt(100 * st.unshot, 1)} % of the energy unshot`]);
    rows.push(['elements', fmt(st.elements)]);
    rows.push(['shown', st.mesh_shots === null ? 'the scene, before the first shot' : `after ${fmt(st.mesh_shots)} shots`]);
    rows.push(['solving for ms', fmt(st.elapsed_ms, 0)]);
  } else if (st.kind === 'cost') {
    rows.push(['triangles', fmt(st.triangles)]);
    rows.push(['BVH nodes', fmt(st.bvh_nodes)]);
    rows.push(['node tests, mean', fmt(st.mean_node_tests, 1)]);
    rows.push(['node tests, most (red)', fmt(st.max_node_tests)]);
    rows.push(['colour scale', 'log: blue 0, green, yellow, red most']);
    if (st.cells) rows.push([`${st.cells.structure || 'bvh'} cells at depth ${st.cells.depth}`, fmt(st.cells.boxes)]);
    if (st.cells && st.cells.resolution) rows.push(['grid resolution', st.cells.resolution.join(' x ')]);
    if (st.cells && st.cells.planes !== undefined) rows.push(['BSP planes drawn', fmt(st.cells.planes)]);
  } else if (st.kind === 'iso') {
    rows.push(['level', fmt(st.level, 2)]);
    rows.push(['triangles', fmt(st.triangles)]);
    rows.push(['marching cubes ms', fmt(st.extract_ms, 1)]);
    rows.push(['extractions stopped', fmt(st.extractions_stopped)]);
  } else if (st.kind === 'bsp') {
    rows.push(['world triangles', fmt(st.world_triangles)]);
    rows.push(['BSP pieces', fmt(st.pieces)]);
    rows.push(['triangles drawn', fmt(st.triangles_drawn)]);
    rows.push(['fragments', fmt(st.fragments)]);
  }
  $('stats').tBodies[0].innerHTML = rows.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join('');
  const legend = $('god_legend');
  legend.classList.toggle('hidden', !st.god);
  if (st.god) {
    const swatch = (c) => `rgb(${c.map((v) => Math.round(255 * Math.sqrt(v))).join(',')})`;
    legend.innerHTML = `<span style="color:${swatch(st.god.drawn_colour)}">■</span> drawn ` +
      Object.entries(st.god.colours).map(([n, c]) => `<span style="color:${swatch(c)}">■</span> ${n}`).join(' ');
  }
  const cull = $('cullstats');
  cull.classList.toggle('hidden', st.kind !== 'raster');
  if (st.kind === 'raster') {
    cull.tBodies[0].innerHTML = st.stages.map((s) =>
      `<tr data-stage="${s.name}"><td>${s.name}</td><td>${fmt(s.objects_in)}</td><td>${fmt(s.objects_culled)}</td>` +
      `<td>${fmt(s.triangles_in)}</td><td>${fmt(s.triangles_culled)}</td><td>${fmt(s.ms, 2)}</td></tr>`).join('');
  }
  const solving = st.kind === 'radiosity_solving'
    ? ` · solving radiosity: ${fmt(st.shots)} shots, ${fmt(100 * st.unshot, 1)} % of the energy unshot` : '';
  setStatus(`frame ${h.seq} · ${fmt(fps(), 1)} fps` + (h.preview ? ' · preview' : '') + solving);
  if (!dragging && !flying()) showCamera(h.camera);
}

function showCamera(p) {
  const v = (a) => a.map((x) => x.toFixed(3).padStart(9)).join(' ');
  $('camera').textContent = `eye    ${v(p.eye)}\ntarget ${v(p.target)}\nup     ${v(p.up)}`;
}

// ---- settings ----
const cullIds = ['pvs', 'portals', 'frustum', 'detail', 'hzb', 'backface'];
const clipIds = ['clip_x0', 'clip_x1', 'clip_y0', 'clip_y1', 'clip_z0', 'clip_z1'];

function showSettings(s) {
  state.settings = s;
  for (const k of ['method', 'spp', 'max_depth', 'exposure', 'tonemap', 'shading', 'format', 'width', 'height']) {
    const el = $(k);
    if (document.activeElement !== el) el.value = s[k];
  }
  $('exposure_out').textContent = s.exposure;
  for (const c of cullIds) $('cull_' + c).checked = !!s.cull[c];
  $('culling').classList.toggle('hidden', s.method !== 'raster');
  $('radiosity').classList.toggle('hidden', s.method !== 'radiosity');
  $('god').checked = !!s.god;
  $('cells_row').classList.toggle('hidden', s.method !== 'raster' && s.method !== 'cost');
  $('iso_row').classList.toggle('hidden', s.method !== 'iso');
  clipIds.forEach((id, i) => { if (document.activeElement !== $(id)) $(id).value = s.clip[i]; });
  if (document.activeElement !== $('iso')) $('iso').value = s.iso;
  $('iso_out').textContent = fmt(s.iso, 2);
  if (document.activeElement !== $('cells')) $('cells').value = s.cells;
  $('structure').value = s.structure;
  $('structure').classList.toggle('hidden', s.method !== 'cost');
  $('wireframe').checked = !!s.wireframe;
  if (document.activeElement !== $('refine')) $('refine').value = s.refine;
  for (const id of ['patch_size', 'element_size']) if (document.activeElement !== $(id)) $(id).value = s[id];
  if (document.activeElement !== $('step')) $('step').value = s.step;
}

function number(id) { return Number($(id).value); }

function bindSettings() {
  const on = (id, f) => $(id).addEventListener('change', () => send({ type: 'settings', ...f() }));
  on('method', () => ({ method: $('method').value }));
  on('spp', () => ({ spp: number('spp') }));
  on('max_depth', () => ({ max_depth: number('max_depth') }));
  on('tonemap', () => ({ tonemap: $('tonemap').value }));
  on('shading', () => ({ shading: $('shading').value }));
  on('format', () => ({ format: $('format').value }));
  on('width', () => ({ width: number('width') }));
  on('height', () => ({ height: number('height') }));
  on('wireframe', () => ({ wireframe: $('wireframe').checked }));
  on('god', () => ({ god: $('god').checked }));
  on('cells', () => ({ cells: number('cells') }));
  on('structure', () => ({ structure: $('structure').value }));
  // A clip box: each axis's start below its end (the server refuses the others).
  for (const [i, id] of clipIds.entries()) {
    $(id).addEventListener('input', () => {
      const c = clipIds.map((k) => number(k));
      const a = i - (i % 2);
      if (c[a] >= c[a + 1]) { if (i % 2) c[i] = Math.min(1, c[a] + 0.01); else c[i] = Math.max(0, c[a + 1] - 0.01); $(id).value = c[i]; }
      send({ type: 'settings', clip: c });
    });
  }
  $('iso').addEventListener('input', () => {
    $('iso_out').textContent = fmt(number('iso'), 2);
    send({ type: 'settings', iso: number('iso') });
  });
  on('refine', () => ({ refine: number('refine') }));
  on('patch_size', () => ({ patch_size: Math.max(0, number('patch_size')) }));
  on('element_size', () => ({ element_size: Math.max(0, number('element_size')) }));
  $('step').addEventListener('input', () => send({ type: 'settings', step: number('step') }));
  $('exposure').addEventListener('input', () => {
    $('exposure_out').textContent = $('exposure').value;
    send({ type: 'settings', exposure: number('exposure') });
  });
  const cull = () => Object.fromEntries(cullIds.map((c) => [c, $('cull_' + c).checked]));
  for (const c of cullIds) $('cull_' + c).addEventListener('change', () => send({ type: 'settings', cull: cull() }));
  $('save').addEventListener('click', () => send({ type: 'save', what: 'png' }));
  $('save_exr').addEventListener('click', () => send({ type: 'save', what: 'exr' }));
  $('save_camera').addEventListener('click', () => send({ type: 'save', what: 'camera' }));
  $('save_transfer').addEventListener('click', () => send({ type: 'save', what: 'transfer' }));
  $('reset').addEventListener('click', () => {
    // A copy: orbit, pan and zoom change the pose in place.
    if (state.hello) state.pose = structuredClone(state.hello.default_camera);
    send({ type: 'reset_camera' });
    showCamera(state.pose);
  });
}

// ---- camera: orbit, pan, zoom, fly ----
let dragging = null;
const keys = new Set();
let pending = false;
const flying = () => [...keys].some((k) => 'wasdqe'.includes(k));

// Send the pose at most once per animation frame; `interactive` while the user moves.
function poseChanged(interactive) {
  showCamera(state.pose);
  if (!interactive) return send({ type: 'camera', ...state.pose, interactive: false });
  if (pending) return;
  pending = true;
  requestAnimationFrame(() => {
    pending = false;
    send({ type: 'camera', ...state.pose, interactive: true });
  });
}

function orbit(dx, dy) {
  const p = state.pose;
  const up = norm(p.up);
  let off = sub(p.eye, p.target);
  off = rotate(off, up, -dx * 0.005);
  const right = norm(cross(sub(p.target, p.eye), up));
  const turned = rotate(off, right, -dy * 0.005);
  // Not over the pole: keep the view at least a little off the up axis.
  const c = dot(norm(turned), up);
  if (Math.abs(c) < 0.995) off = turned;
  p.eye = add(p.target, off);
}

function pan(dx, dy) {
  const p = state.pose;
  const f = sub(p.target, p.eye);
  const d = len(f);
  const right = norm(cross(f, p.up));
  const up = norm(cross(right, f));
  const k = d * 0.0015;
  const move = add(mul(right, -dx * k), mul(up, dy * k));
  p.eye = add(p.eye, move);
  p.target = add(p.target, move);
}

function zoom(amount) {
  const p = state.pose;
  const off = sub(p.eye, p.target);
  const s = Math.exp(amount * 0.001);
  if (len(off) * s > 1e-4) p.eye = add(p.target, mul(off, s));
}

function sceneSize() {
  const b = state.hello && state.hello.bounds;
  return b ? len(sub(b[1], b[0])) : 10;
}

function fly(dt) {
  const p = state.pose;
  const f = norm(sub(p.target, p.eye));
  const right = norm(cross(f, p.up));
  const up = norm(p.up);
  const speed = sceneSize() * 0.15 * dt * (keys.has('shift') ? 4 : 1);
  let m = [0, 0, 0];
  if (keys.has('w')) m = add(m, f);
  if (keys.has('s')) m = sub(m, f);
  if (keys.has('d')) m = add(m, right);
  if (keys.has('a')) m = sub(m, right);
  if (keys.has('e')) m = add(m, up);
  if (keys.has('q')) m = sub(m, up);
  if (len(m) === 0) return false;
  m = mul(norm(m), speed);
  p.eye = add(p.eye, m);
  p.target = add(p.target, m);
  return true;
}

function bindCamera() {
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    if (!state.pose) return;
    canvas.focus();
    canvas.setPointerCapture(e.pointerId);
    dragging = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!dragging) return;
    const dx = e.clientX - dragging.x, dy = e.clientY - dragging.y;
    dragging.x = e.clientX; dragging.y = e.clientY;
    if (dragging.pan) pan(dx, dy); else orbit(dx, dy);
    poseChanged(true);
  });
  const end = () => {
    if (!dragging) return;
    dragging = null;
    poseChanged(false);
  };
  canvas.addEventListener('pointerup', end);
  canvas.addEventListener('pointercancel', end);
  canvas.addEventListener('wheel', (e) => {
    if (!state.pose) return;
    e.preventDefault();
    zoom(e.deltaY);
    poseChanged(false);
  }, { passive: false });
  canvas.addEventListener('keydown', (e) => {
    const k = e.key.toLowerCase();
    if (!'wasdqe'.includes(k) && k !== 'shift') return;
    keys.add(k);
    if (!flyLoop) { lastFly = performance.now(); flyLoop = requestAnimationFrame(flyStep); }
  });
  canvas.addEventListener('keyup', (e) => keys.delete(e.key.toLowerCase()));
  canvas.addEventListener('blur', () => keys.clear());
}

let flyLoop = 0, lastFly = 0;
function flyStep(now) {
  const dt = Math.min(0.1, (now - lastFly) / 1000);
  lastFly = now;
  if (state.pose && fly(dt)) {
    poseChanged(true);
    flyLoop = requestAnimationFrame(flyStep);
  } else {
    flyLoop = 0;
    if (state.pose) poseChanged(false);
  }
}

// ---- the transfer-function editor: opacity points over the log histogram ----
const tfCanvas = $('tf');
const tfCtx = tfCanvas.getContext('2d');
let tfDrag = -1, tfPending = false;
const PAD = 6;

function tfToCanvas([v, a]) {
  const [lo, hi] = state.tf.range;
  const w = tfCanvas.width - 2 * PAD, h = tfCanvas.height - 2 * PAD - 10;
  return [PAD + (hi > lo ? (v - lo) / (hi - lo) : 0.5) * w, PAD + (1 - a) * h];
}

function tfFromCanvas(x, y) {
  const [lo, hi] = state.tf.range;
  const w = tfCanvas.width - 2 * PAD, h = tfCanvas.height - 2 * PAD - 10;
  const u = Math.min(1, Math.max(0, (x - PAD) / w));
  const a = Math.min(1, Math.max(0, 1 - (y - PAD) / h));
  return [lo + u * (hi - lo), a];
}

function colorAt(v) {
  const c = state.tf.colors;
  if (!c.length) return [1, 1, 1];
  if (v <= c[0][0]) return c[0][1];
  for (let i = 1; i < c.length; i++) {
    if (v <= c[i][0]) {
      const t = (v - c[i - 1][0]) / ((c[i][0] - c[i - 1][0]) || 1);
      return c[i - 1][1].map((x, k) => x + t * (c[i][1][k] - x));
    }
  }
  return c[c.length - 1][1];
}

function drawTransfer() {
  const tf = state.tf, W = tfCanvas.width, H = tfCanvas.height;
  tfCtx.clearRect(0, 0, W, H);
  const hist = tf.histogram, n = hist.length;
  const top = Math.log1p(Math.max(...hist, 1));
  tfCtx.fillStyle = '#3a3f47';
  for (let i = 0; i < n; i++) {
    const h = (H - 2 * PAD - 10) * Math.log1p(hist[i]) / top;
    tfCtx.fillRect(PAD + i * (W - 2 * PAD) / n, H - PAD - 10 - h, Math.max(1, (W - 2 * PAD) / n), h);
  }
  // The colour of each value along the bottom.
  const [lo, hi] = tf.range;
  for (let x = 0; x < W - 2 * PAD; x++) {
    const c = colorAt(lo + (hi - lo) * x / (W - 2 * PAD)).map((v) => Math.round(255 * Math.min(1, Math.max(0, v))));
    tfCtx.fillStyle = `rgb(${c[0]},${c[1]},${c[2]})`;
    tfCtx.fillRect(PAD + x, H - PAD - 6, 1, 6);
  }
  tfCtx.strokeStyle = '#eee';
  tfCtx.beginPath();
  tf.opacity.forEach((p, i) => { const [x, y] = tfToCanvas(p); if (i) tfCtx.lineTo(x, y); else tfCtx.moveTo(x, y); });
  tfCtx.stroke();
  tfCtx.fillStyle = '#fc6';
  for (const p of tf.opacity) { const [x, y] = tfToCanvas(p); tfCtx.fillRect(x - 3, y - 3, 7, 7); }
  // The colour points as ticks on the strip.
  tfCtx.fillStyle = '#fff';
  for (const p of tf.colors) { const [x] = tfToCanvas([p[0], 0]); tfCtx.fillRect(x - 1, H - PAD - 9, 3, 3); }
  $('tf_info').textContent = `${tf.opacity.length} points · values ${fmt(lo, 2)} to ${fmt(hi, 2)}`;
}

// At most once per animation frame while a point is dragged (`interactive`: frames in flight
// finish), then once more when it is let go (a frame still running for an older edit stops).
function sendTransfer(interactive = false) {
  drawTransfer();
  if (!interactive) return send({ type: 'transfer', opacity: state.tf.opacity });
  if (tfPending) return;
  tfPending = true;
  requestAnimationFrame(() => {
    tfPending = false;
    if (tfDrag >= 0) send({ type: 'transfer', opacity: state.tf.opacity, interactive: true });
  });
}
state.sendTransfer = sendTransfer;

function tfEventPos(e) {
  const r = tfCanvas.getBoundingClientRect();
  return [(e.clientX - r.left) * tfCanvas.width / r.width, (e.clientY - r.top) * tfCanvas.height / r.height];
}

function tfNearest(x, y) {
  let best = -1, bestD = 10;
  state.tf.opacity.forEach((p, i) => {
    const [px, py] = tfToCanvas(p);
    const d = Math.hypot(px - x, py - y);
    if (d < bestD) { best = i; bestD = d; }
  });
  return best;
}

// The colour strip along the bottom: a click sets the colour at that value (the nearest
// colour point within a few pixels, or a new one), from the colour picker.
let tfColorAt = null;
function onStrip(y) { return y >= tfCanvas.height - PAD - 8; }
function setColor(value, rgb) {
  const c = state.tf.colors;
  const [lo, hi] = state.tf.range;
  const near = c.findIndex((p) => Math.abs(p[0] - value) <= 4 * (hi - lo) / (tfCanvas.width - 2 * PAD));
  if (near >= 0) c[near][1] = rgb; else { c.push([value, rgb]); c.sort((a, b) => a[0] - b[0]); }
  drawTransfer();
  send({ type: 'transfer', colors: c.map(([v, [r, g, b]]) => [v, r, g, b]) });
}
state.setColor = setColor;
const hex = (rgb) => '#' + rgb.map((v) => Math.round(255 * Math.min(1, Math.max(0, v))).toString(16).padStart(2, '0')).join('');

function bindTransfer() {
  $('tf_color').addEventListener('input', () => {
    if (tfColorAt === null) return;
    const h = $('tf_color').value;
    setColor(tfColorAt, [1, 3, 5].map((i) => parseInt(h.slice(i, i + 2), 16) / 255));
  });
  tfCanvas.addEventListener('pointerdown', (e) => {
    if (!state.tf) return;
    const [x, y] = tfEventPos(e);
    if (onStrip(y)) {
      tfColorAt = tfFromCanvas(x, 0)[0];
      $('tf_color').value = hex(colorAt(tfColorAt));
      $('tf_color').click();
      return;
    }
    tfDrag = tfNearest(x, y);
    if (tfDrag < 0) {
      state.tf.opacity.push(tfFromCanvas(x, y));
      state.tf.opacity.sort((a, b) => a[0] - b[0]);
      tfDrag = tfNearest(x, y);
      sendTransfer();
    }
    tfCanvas.setPointerCapture(e.pointerId);
  });
  tfCanvas.addEventListener('pointermove', (e) => {
    if (tfDrag < 0) return;
    const p = tfFromCanvas(...tfEventPos(e));
    state.tf.opacity[tfDrag] = p;
    state.tf.opacity.sort((a, b) => a[0] - b[0]);
    tfDrag = state.tf.opacity.indexOf(p);
    sendTransfer(true);
  });
  const end = () => { if (tfDrag >= 0) { tfDrag = -1; sendTransfer(); } };
  tfCanvas.addEventListener('pointerup', end);
  tfCanvas.addEventListener('pointercancel', end);
  tfCanvas.addEventListener('dblclick', (e) => {
    const i = tfNearest(...tfEventPos(e));
    if (i >= 0 && state.tf.opacity.length > 1) { state.tf.opacity.splice(i, 1); sendTransfer(); }
  });
}

// ---- the world's camera path, played at 30 poses a second ----
let playing = 0;
function bindPath() {
  $('play').addEventListener('click', () => {
    if (playing) return stopPath();
    let k = 0;
    $('play').textContent = 'stop';
    playing = setInterval(() => {
      const path = state.hello.path;
      if (k >= path.length) return stopPath();
      state.pose = { ...path[k++] };
      state.pathFrame = k;
      send({ type: 'camera', ...state.pose, interactive: true });
      showCamera(state.pose);
    }, 33);
  });
}
function stopPath() {
  clearInterval(playing);
  playing = 0;
  $('play').textContent = 'play camera path';
  poseChanged(false);
}

bindSettings();
bindCamera();
bindPath();
bindTransfer();
connect();
