// Ground-station page: one Server-Sent-Events stream (frames at the chosen display rate, state
// when it changes) and a few JSON POSTs (gains, arm, setpoint, recording).
'use strict';

const C = {est: '#5fa8ff', sp: '#e0a030', truth: '#4caf50', board: '#c678dd',
           x: '#e05050', y: '#4caf50', z: '#5fa8ff', l: '#5fa8ff', r: '#e0a030',
           bl: '#8fc8ff', br: '#f0c870'};
const $ = id => document.getElementById(id);

function chart(id, title, unit, series, minSpan) {
  return new StripChart($(id), {title, unit, series, minSpan});
}
const attitudeSeries = [{label: 'estimate', color: C.est}, {label: 'setpoint', color: C.sp},
                        {label: 'truth (sim)', color: C.truth}, {label: 'board', color: C.board}];
const charts = {
  roll: chart('chart-roll', 'Roll', 'deg', attitudeSeries, 2),
  pitch: chart('chart-pitch', 'Pitch', 'deg', attitudeSeries, 2),
  yaw: chart('chart-yaw', 'Yaw', 'deg', attitudeSeries, 2),
  gyro: chart('chart-gyro', 'Gyro (imu/data_raw)', 'deg/s',
              [{label: 'x', color: C.x}, {label: 'y', color: C.y}, {label: 'z', color: C.z}], 2),
  accel: chart('chart-accel', 'Accelerometer (imu/data_raw)', 'm/s²',
               [{label: 'x', color: C.x}, {label: 'y', color: C.y}, {label: 'z', color: C.z}], 1),
  control: chart('chart-control', 'PID outputs (control/<axis>)', 'µs',
                 [{label: 'roll', color: C.x}, {label: 'pitch', color: C.y},
                  {label: 'yaw', color: C.z}], 10),
  motors: chart('chart-motors', 'Motors', 'µs PWM',
                [{label: 'left', color: C.l}, {label: 'right', color: C.r},
                 {label: 'board left', color: C.bl}, {label: 'board right', color: C.br}], 20),
  servos: chart('chart-servos', 'Tilt servos', 'µs PWM',
                [{label: 'left', color: C.l}, {label: 'right', color: C.r},
                 {label: 'board left', color: C.bl}, {label: 'board right', color: C.br}], 20),
};
// frame series key -> [[chart, series index, value index in the points]]
const routes = {
  attitude: [['roll', 0, 1], ['pitch', 0, 2], ['yaw', 0, 3]],
  setpoint: [['roll', 1, 1], ['pitch', 1, 2], ['yaw', 1, 3]],
  truth: [['roll', 2, 1], ['pitch', 2, 2], ['yaw', 2, 3]],
  board: [['roll', 3, 1], ['pitch', 3, 2], ['yaw', 3, 3]],
  gyro: [['gyro', 0, 1], ['gyro', 1, 2], ['gyro', 2, 3]],
  accel: [['accel', 0, 1], ['accel', 1, 2], ['accel', 2, 3]],
  control_roll: [['control', 0, 2]], control_pitch: [['control', 1, 2]],
  control_yaw: [['control', 2, 2]],
  motors: [['motors', 0, 1], ['motors', 1, 2]],
  board_motors: [['motors', 2, 1], ['motors', 3, 2]],
  servos: [['servos', 0, 1], ['servos', 1, 2]],
  board_servos: [['servos', 2, 1], ['servos', 3, 2]],
};

let frames = 0;
let source = null;

function connect() {
  if (source) source.close();
  source = new EventSource(`events?rate=${$('rate').value}&signs=${$('signs').value}`);
  source.addEventListener('open', () => setPill('stream-status', 'ok', 'live'));
  source.addEventListener('error', () => setPill('stream-status', 'bad', 'reconnecting…'));
  source.addEventListener('frame', e => onFrame(JSON.parse(e.data)));
  source.addEventListener('state', e => onState(JSON.parse(e.data)));
}
$('rate').addEventListener('change', connect);
$('signs').addEventListener('change', () => {
  const suffix = $('signs').value === 'aircraft' ? ', aircraft signs' : '';
  for (const [key, title] of [['roll', 'Roll'], ['pitch', 'Pitch'], ['yaw', 'Yaw']]) {
    charts[key].title = title + suffix;
    charts[key].clear();
  }
  connect();
});

function setPill(id, cls, text) { const el = $(id); el.className = `pill ${cls}`; el.textContent = text; }
function setMsg(id, ok, text) {
  const el = $(id);
  el.className = `msg ${ok ? 'ok' : 'err'}`;
  el.textContent = text;
  el.title = text;  // the whole answer, when the header cuts it
}

function onFrame(f) {
  frames += 1;
  document.body.dataset.frames = String(frames);
  for (const [key, points] of Object.entries(f.series)) {
    for (const [name, si, vi] of (routes[key] || [])) charts[name].add(si, points[0], points[vi]);
  }
  const rows = Object.entries(f.rates).sort().map(([t, hz]) =>
    `<tr><td>${esc(t)}</td><td class="num">${hz === null ? '–' : hz.toFixed(1)} Hz</td></tr>`);
  $('rates').tBodies[0].innerHTML = rows.join('') || '<tr><td class="dim">no topics yet</td></tr>';
  followGraph(f);
  const v = [];
  // null: not a finite number (the server sends NaN as null)
  if (f.values.throttle != null) v.push(`throttle setpoint ${f.values.throttle.toFixed(0)} µs`);
  if (f.values.battery && f.values.battery.voltage != null) v.push(`battery ${f.values.battery.voltage.toFixed(2)} V`);
  if (v.length) $('values').textContent = v.join(' · ');
}

function render() {
  for (const c of Object.values(charts)) c.draw();
  requestAnimationFrame(render);
}
requestAnimationFrame(render);

// -- state: gains, diagnostics, services ---------------------------------------------------------
const LEVELS = ['OK', 'WARN', 'ERROR', 'STALE'];
let gainLayout = '';

function onState(s) {
  const armed = s.armed === null ? 'armed: ?' : (s.armed ? 'ARMED' : 'disarmed');
  setPill('armed', s.armed ? 'warn' : '', armed + (s.services.arm ? '' : ' (no arm service)'));
  const loop = s.loop;  // the mixer's loop health: rate, latency, missed samples, saturation
  setPill('loop', loop ? ['ok', 'warn', 'bad', 'bad'][loop.level] || 'bad' : '',
          loop ? `loop: ${LEVELS[loop.level] || loop.level}` : 'loop: ?');
  $('loop').title = loop ? `${loop.name}: ${loop.message}` : 'no loop health on /diagnostics yet';
  $('diagnostics').tBodies[0].innerHTML = s.diagnostics.map(d =>
    `<tr><td>${esc(d.name)}</td><td class="lvl${d.level}">${LEVELS[d.level] || d.level}</td>` +
    `<td>${esc(d.message)}</td><td class="num dim">${d.age}s</td></tr>`).join('') ||
    '<tr><td class="dim">nothing on /diagnostics yet</td></tr>';
  $('foxglove').textContent = s.foxglove
    ? `Foxglove: open connection → Foxglove WebSocket → ${s.foxglove}` : 'Foxglove endpoint off';
  renderGains(s.gains);
}

function renderGains(gains) {
  const layout = JSON.stringify(Object.entries(gains).map(([n, t]) => [n, Object.keys(t)]));
  const box = $('gains');
  if (layout !== gainLayout) {
    gainLayout = layout;
    box.innerHTML = Object.keys(gains).length ? '' : '<p class="dim">no PID node or bridge found yet</p>';
    for (const [node, table] of Object.entries(gains)) {
      const div = document.createElement('div');
      div.className = 'gain-node';
      div.innerHTML = `<h3>${esc(node)}</h3><details><summary class="dim">more parameters</summary></details>`;
      const more = div.querySelector('details');
      for (const [name, p] of Object.entries(table)) {
        const row = document.createElement('div');
        row.className = 'gain-row';
        const range = `${p.min === null ? '' : p.min} … ${p.max === null ? '' : p.max}`;
        row.innerHTML = `<label title="${esc(p.description)}">${esc(name)}</label>` +
          `<input data-node="${esc(node)}" data-param="${esc(name)}" inputmode="decimal">` +
          `<button>set</button><span class="range">${esc(range)}</span>` +
          `<span class="gain-reason msg" data-node="${esc(node)}" data-param="${esc(name)}"></span>`;
        const input = row.querySelector('input');
        const send = () => setGain(node, name, input, row.querySelector('.gain-reason'));
        row.querySelector('button').addEventListener('click', send);
        input.addEventListener('keydown', e => { if (e.key === 'Enter') send(); });
        if (/(^|\.)k[pid]$/.test(name)) div.insertBefore(row, more); else more.appendChild(row);
      }
      if (more.children.length === 1) more.remove();
      box.appendChild(div);
    }
  }
  for (const input of box.querySelectorAll('input')) {
    const p = gains[input.dataset.node][input.dataset.param];
    if (document.activeElement !== input && !input.dataset.editing) input.value = String(p.value);
  }
}

async function post(path, body) {
  try {
    const r = await fetch(path, {method: 'POST', headers: {'Content-Type': 'application/json'},
                                 body: JSON.stringify(body)});
    return await r.json();
  } catch (e) {
    return {ok: false, reason: `ground station unreachable: ${e}`};
  }
}

async function setGain(node, name, input, reasonEl) {
  const value = Number(input.value);
  if (input.value.trim() === '' || !isFinite(value)) {
    reasonEl.className = 'gain-reason msg err';
    reasonEl.textContent = `not a number: ${input.value}`;
    return;
  }
  input.dataset.editing = '1';
  const r = await post('api/param', {node, name, value});
  delete input.dataset.editing;
  reasonEl.className = `gain-reason msg ${r.ok ? 'ok' : 'err'}`;
  reasonEl.textContent = r.ok ? `${name} = ${value} accepted` : `rejected: ${r.reason}`;
}

// -- arm, record, setpoints ----------------------------------------------------------------------
async function arm(on) {
  const r = await post('api/arm', {arm: on});
  setMsg('arm-msg', r.ok, r.reason || (r.ok ? (on ? 'armed' : 'disarmed') : 'refused'));
}
$('arm').addEventListener('click', () => arm(true));
$('disarm').addEventListener('click', () => arm(false));

async function record(action) {
  const r = await post('api/record', {action});
  setMsg('rec-msg', r.ok, r.reason || (r.ok ? `recording ${action}ed` : 'refused'));
}
$('rec-start').addEventListener('click', () => record('start'));
$('rec-stop').addEventListener('click', () => record('stop'));

const sliders = ['roll', 'pitch', 'yaw', 'throttle'];
let pending = {}, timer = null, lastTouch = 0;

// Sliders show the graph's current setpoint (the setpoint node's, another station's) unless the
// user moved one in the last 2 s.
function followGraph(f) {
  if (performance.now() - lastTouch < 2000) return;
  const sp = f.series.setpoint;
  const values = {throttle: f.values.throttle};
  if (sp) Object.assign(values, {roll: sp[1], pitch: sp[2], yaw: sp[3]});
  for (const [key, v] of Object.entries(values)) {
    if (v === undefined || v === null) continue;
    const el = $(`sp-${key}`);
    if (document.activeElement === el) continue;
    el.value = v;
    $(`sp-${key}-val`).textContent = key === 'throttle' ? `${v.toFixed(0)} µs` : `${v.toFixed(1)}°`;
  }
}

function sliderChanged(key) {
  lastTouch = performance.now();
  const v = Number($(`sp-${key}`).value);
  $(`sp-${key}-val`).textContent = key === 'throttle' ? `${v.toFixed(0)} µs` : `${v.toFixed(1)}°`;
  pending[key] = v;
  if (!timer) timer = setTimeout(flushSetpoint, 100);  // at most 10 setpoints/s while dragging
}
async function flushSetpoint() {
  timer = null;
  const body = {...pending, signs: $('signs').value}; pending = {};
  const r = await post('api/setpoint', body);
  setMsg('sp-msg', r.ok, r.ok ? 'sent' : r.reason);
}
for (const key of sliders) $(`sp-${key}`).addEventListener('input', () => sliderChanged(key));
$('sp-zero').addEventListener('click', () => {
  for (const key of ['roll', 'pitch', 'yaw']) { $(`sp-${key}`).value = 0; sliderChanged(key); }
});

function esc(s) {
  return String(s).replace(/[&<>"']/g, c => ({'&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;'}[c]));
}

connect();
