// bolt_vib_ros dashboard page: one WebSocket, two uPlot charts, controls through ROS.
'use strict';

const $ = (id) => document.getElementById(id);
let socket = null;
let plots = null;
// The plots: height (px) and series after time.
const PLOTS = {
  clamp: [230, [{ label: 'F_c (N)', stroke: '#1f5fbf', width: 1 },
    { label: 'P (N)', stroke: '#c03030', dash: [6, 4], width: 1 }]],
  twist: [170, [{ label: 'twist (rad)', stroke: '#2a8a2a', width: 1 }]],
};

function plotWidth() {
  return Math.max(200, Math.floor($('plot-clamp').parentElement.clientWidth - 10));
}

function makePlots() {
  const made = { width: plotWidth() };
  for (const [name, [height, series]] of Object.entries(PLOTS)) {
    made[name] = new uPlot({ width: made.width, height, scales: { x: { time: false } },
      legend: { show: true }, cursor: { drag: { x: false, y: false } },
      axes: [{}, { size: 70 }], series: [{ label: 't (s)' }, ...series],
    }, [[], ...series.map(() => [])], $('plot-' + name));
  }
  return made;
}

function text(id, value) {
  const el = $(id);
  if (el && el.textContent !== String(value)) el.textContent = String(value);
}

function fixed(value, digits) {
  const x = Number(value);
  return (value === null || value === undefined || value === 'n/a' || !isFinite(x))
    ? '-' : x.toFixed(digits);
}

function levelBadge(id, level) {
  text(id, level);
  $(id).className = 'badge ' + level;
}

function element(tag, className, content = '') {
  return Object.assign(document.createElement(tag), { className, textContent: content });
}

function showStatus(st) {
  if (!st) { levelBadge('level', 'STALE'); text('status-message', 'no /diagnostics from the bolt yet'); return; }
  const v = st.values;
  levelBadge('level', st.level);
  text('status-message', st.message);
  text('rtf', fixed(v.real_time_factor, 2));
  for (const [id, key] of [['rtf-target', 'real_time_factor_target'], ['preload', 'preload'],
    ['thread-mode', 'thread_mode'], ['head-mode', 'head_mode'], ['base-mode', 'base_contact']]) {
    text(id, v[key] === undefined ? '-' : v[key]);
  }
  for (const [name, key] of [['preload', 'preload'], ['accel_amplitude', 'accel_amplitude'],
    ['frequency', 'frequency'], ['real_time_factor', 'real_time_factor_target']]) {
    if (v[key] !== undefined) $('param-' + name).placeholder = v[key];
  }
  text('input-state', v.input_state === undefined ? 'n/a (sine)' : v.input_state);
  text('run-state', v.diverged === 'True' ? 'diverged' : (v.paused === 'True' ? 'paused' : 'running'));
  for (const kind of ['contact', 'stick', 'slip']) {
    for (const side of ['thread', 'head', 'base']) {   // no stick or slip cell for base
      text(kind + '-' + side, fixed(v[kind + '_fraction_' + side], 3));
    }
  }
}

function showMonitors(list) {
  $('monitor').classList.toggle('hidden', list.length === 0);
  $('monitor-list').replaceChildren(...list.map((m) => {
    const row = element('div', 'monitor-row');
    row.append(element('span', 'badge ' + m.level, m.level),
      element('span', 'monitor-message', ' ' + m.name + ': ' + m.message));
    return row;
  }));
}

function onUpdate(d) {
  text('bolt-name', d.bolt);
  showStatus(d.status);
  showMonitors(d.monitors);
  text('received', d.counts.clamp_force);
  if (!d.latest) return;
  $('clamp-force').dataset.stampNs = d.latest.stamp_ns;
  text('clamp-force', fixed(d.latest.clamp_force, 3));
  text('twist', d.latest.twist === null ? '-' : Number(d.latest.twist).toExponential(3));
  text('sim-time', fixed(d.latest.t, 3));
  const p = d.status && d.status.values.preload !== undefined ? Number(d.status.values.preload) : null;
  plots.clamp.setData([d.clamp.t, d.clamp.y, d.clamp.t.map(() => p)], false);
  plots.twist.setData([d.twist.t, d.twist.y], false);
  for (const name of Object.keys(PLOTS)) {
    plots[name].setScale('x', { min: d.latest.t - d.window, max: d.latest.t });
  }
}

function onResult(r) {
  const target = r.op === 'set' ? $('param-result') : $('control-result');
  target.textContent = (r.op === 'set' ? r.name + ': ' : r.op + ': ') + r.message;
  target.className = 'result ' + (r.ok ? 'good' : 'bad');
}

function send(obj) {
  if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(obj));
}

function connect() {
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  socket = new WebSocket(proto + '//' + location.host + '/ws');
  socket.onopen = () => {
    levelBadge('connection', 'OK');
    text('connection', 'connected');
    send({ op: 'view', width: plots.width });
  };
  socket.onmessage = (ev) => {
    const d = JSON.parse(ev.data);
    if (d.type === 'update') onUpdate(d);
    else if (d.type === 'result') onResult(d);
  };
  socket.onclose = () => {
    levelBadge('connection', 'STALE');
    text('connection', 'disconnected, retrying');
    setTimeout(connect, 1000);
  };
}

window.addEventListener('load', () => {
  plots = makePlots();
  window.addEventListener('resize', () => {
    plots.width = plotWidth();
    for (const [name, [height]] of Object.entries(PLOTS)) {
      plots[name].setSize({ width: plots.width, height });
    }
    send({ op: 'view', width: plots.width });
  });
  $('pause').addEventListener('click', () => send({ op: 'pause', value: true }));
  $('resume').addEventListener('click', () => send({ op: 'pause', value: false }));
  $('reset').addEventListener('click', () => send({ op: 'reset' }));
  for (const button of document.querySelectorAll('button[data-param]')) {
    button.addEventListener('click', () => {
      const name = button.dataset.param;
      send({ op: 'set', name, value: $('param-' + name).value });
    });
  }
  $('params').addEventListener('submit', (ev) => ev.preventDefault());
  connect();
});
