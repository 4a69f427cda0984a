// bolt_vib_ros dashboard page: one WebSocket, two uPlot charts, controls through ROS.
'use strict';

const $ = (id) => document.getElementById(id);
let socket = null;
let plots = null;

function plotWidth() {
  return Math.max(200, Math.floor($('plot-clamp').parentElement.clientWidth - 10));
}

function makePlots() {
  const w = plotWidth();
  const common = { width: w, height: 230, scales: { x: { time: false } },
    legend: { show: true }, cursor: { drag: { x: false, y: false } },
    axes: [{}, { size: 70 }] };
  const clamp = new uPlot(Object.assign({}, common, {
    series: [{ label: 't (s)' },
      { label: 'F_c (N)', stroke: '#1f5fbf', width: 1 },
      { label: 'P (N)', stroke: '#c03030', dash: [6, 4], width: 1 }],
  }), [[], [], []], $('plot-clamp'));
  const twist = new uPlot(Object.assign({}, common, {
    height: 170,
    series: [{ label: 't (s)' }, { label: 'twist (rad)', stroke: '#2a8a2a', width: 1 }],
  }), [[], []], $('plot-twist'));
  return { clamp, twist, width: w };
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
  const el = $(id);
  text(id, level);
  el.className = 'badge ' + level;
}

function showStatus(st) {
  if (!st) { levelBadge('level', 'STALE'); text('status-message', 'no /diagnostics from the bolt yet'); return; }
  const v = st.values;
  levelBadge('level', st.level);
  text('status-message', st.message);
  text('rtf', fixed(v.real_time_factor, 2));
  text('rtf-target', v.real_time_factor_target === undefined ? '-' : v.real_time_factor_target);
  text('preload', v.preload === undefined ? '-' : v.preload);
  for (const name of ['preload', 'accel_amplitude', 'frequency']) {
    if (v[name] !== undefined) $('param-' + name).placeholder = v[name];
  }
  if (v.real_time_factor_target !== undefined) $('param-real_time_factor').placeholder = v.real_time_factor_target;
  text('input-state', v.input_state === undefined ? 'n/a (sine)' : v.input_state);
  text('run-state', v.diverged === 'True' ? 'diverged' : (v.paused === 'True' ? 'paused' : 'running'));
  for (const side of ['thread', 'head', 'base']) {
    text('contact-' + side, fixed(v['contact_fraction_' + side], 3));
  }
  for (const side of ['thread', 'head']) {
    text('stick-' + side, fixed(v['stick_fraction_' + side], 3));
    text('slip-' + side, fixed(v['slip_fraction_' + side], 3));
  }
  text('thread-mode', v.thread_mode === undefined ? '-' : v.thread_mode);
  text('head-mode', v.head_mode === undefined ? '-' : v.head_mode);
  text('base-mode', v.base_contact === undefined ? '-' : v.base_contact);
}

function showMonitors(list) {
  const box = $('monitor');
  box.classList.toggle('hidden', list.length === 0);
  const host = $('monitor-list');
  host.replaceChildren(...list.map((m) => {
    const row = document.createElement('div');
    row.className = 'monitor-row';
    const badge = document.createElement('span');
    badge.className = 'badge ' + m.level;
    badge.textContent = m.level;
    const msg = document.createElement('span');
    msg.className = 'monitor-message';
    msg.textContent = ' ' + m.name + ': ' + m.message;
    row.append(badge, msg);
    return row;
  }));
}

function onUpdate(d) {
  text('bolt-name', d.bolt);
  showStatus(d.status);
  showMonitors(d.monitors);
  text('received', d.counts.clamp_force);
  if (!d.latest) return;
  const el = $('clamp-force');
  el.dataset.stampNs = d.latest.stamp_ns;
  text('clamp-force', fixed(d.latest.clamp_force, 3));
  text('twist', d.latest.twist === null ? '-' : Number(d.latest.twist).toExponential(3));
  text('sim-time', fixed(d.latest.t, 3));
  const p = d.status && d.status.values.preload !== undefined ? Number(d.status.values.preload) : null;
  const c = d.clamp;
  const ref = c.t.map(() => p);
  const t0 = d.latest.t - d.window;
  plots.clamp.setData([c.t, c.y, ref], false);
  plots.clamp.setScale('x', { min: t0, max: d.latest.t });
  plots.twist.setData([d.twist.t, d.twist.y], false);
  plots.twist.setScale('x', { min: t0, max: d.latest.t });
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
    const w = plotWidth();
    plots.width = w;
    plots.clamp.setSize({ width: w, height: 230 });
    plots.twist.setSize({ width: w, height: 170 });
    send({ op: 'view', width: w });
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
