// tankd's live dashboard: Server-Sent Events from tank-monitor's GET /events,
// drawn with Debian's dygraphs over a moving window. Read-only: the page
// sends nothing but the GET of its stream, which EventSource reopens by
// itself (the server replays the window on every open).
'use strict';
(function () {
  // The safety states (names, which are faults, which let the law's flow through, colours): config/names.json,
  // generated from the safety layer's table, which tank-monitor embeds here (embed_assets.cmake).
  const NAMES = /*@names.json@*/ null;
  const STATES = new Map(NAMES.safety_states.map((s) => [s.name, s]));
  // The dashboard's own state while tank-monitor cannot read tankd (not a safety state).
  const DOWN = 'down', DOWN_COLOUR = '#3f3f46';
  const stateColour = (n) => (n === DOWN ? DOWN_COLOUR : (STATES.get(n) || {}).colour);
  const STALE_MS = 3000;

  const $ = (id) => document.getElementById(id);
  let windowMs = 300000;
  const level = [], flow = [], fault = [], latency = [];
  let segments = [];   // safety state over time: {t0, t1, state}
  let marks = [];      // fault detected (or, without a detector, faults listed): {t0, t1}
  let hasEstimate = false;
  let lastWallMs = null, lastPerf = 0;
  let dirty = false;
  const graphs = {};

  // What the page shows, for people reading the code and for the browser test.
  const api = window.tankDashboard = {
    samples: 0, statuses: 0, opens: 0, up: null, state: null, latest: null, reason: '',
    badge: () => $('state').textContent,
    lastPlotted: () => (level.length ? level[level.length - 1] : null),
    // [time in ms, level in mm] of the level graph's last drawn row (null before it is drawn).
    plottedLevel: () => {
      const g = graphs.level;
      if (!g || g.numRows() === 0) return null;
      const i = g.numRows() - 1;
      return [g.getValue(i, 0), g.getValue(i, 1)];
    },
  };

  // A sample event's field by its telemetry path ("timing.latency_us"); undefined when the event lacks it.
  const at = (s, path) => path.split('.').reduce((o, k) => (o === null || o === undefined ? undefined : o[k]), s);
  const orNull = (v) => (v === undefined ? null : v);
  const mm = (m) => (m === null || m === undefined ? null : m * 1000);
  const lpm = (q) => (q === null || q === undefined ? null : q * 60000);
  const fmt = (v, d) => (v === null || v === undefined ? '–' : v.toFixed(d));

  function nowMs() {
    return lastWallMs === null ? Date.now() : lastWallMs + (performance.now() - lastPerf);
  }

  function extend(list, key, value, ms) {
    const last = list.length ? list[list.length - 1] : null;
    if (last && last[key] === value) { last.t1 = ms; return; }
    if (last) last.t1 = ms;
    const item = { t0: ms, t1: ms };
    item[key] = value;
    list.push(item);
  }
  function mark(on, ms) {
    const last = marks.length ? marks[marks.length - 1] : null;
    if (on) {
      if (last && last.open) last.t1 = ms; else marks.push({ t0: ms, t1: ms, open: true });
    } else if (last && last.open) {
      last.t1 = ms; last.open = false;
    }
  }

  function setBadge(text, cls, title) {
    const b = $('state');
    b.textContent = text;
    b.className = 'badge state-' + cls;
    // A safety state's badge colour is its row's; the others' (down, stale, none) are dashboard.css's.
    b.style.background = STATES.has(cls) ? STATES.get(cls).badge_colour : '';
    b.title = title || '';
  }

  function reset() {
    for (const a of [level, flow, fault, latency]) a.length = 0;
    segments = []; marks = []; hasEstimate = false;
  }

  function gap(ms) {
    const d = new Date(ms);
    level.push([d, null, null]);
    flow.push([d, null, null, null]);
    fault.push([d, null]);
    latency.push([d, null, null, null]);
  }

  // The diagnosis in a few words: the class and the magnitude that belongs to it (the others are null), and the
  // sensor check when it condemns; '–' for a tankd without diagnosis.
  function diagnosisText(s) {
    const cls = at(s, 'fault.class'), check = at(s, 'fault.sensor_check');
    if (cls === undefined) return '–';
    const alpha = at(s, 'fault.alpha'), lost = at(s, 'fault.leak_flow_m3_s'), offset = at(s, 'fault.sensor_offset_m');
    let t = 'diagnosis: ' + cls;
    if (alpha !== null && alpha !== undefined) t += ' α ' + fmt(alpha, 2);
    if (lost !== null && lost !== undefined) t += ' ' + fmt(lpm(lost), 2) + ' L/min lost';
    if (offset !== null && offset !== undefined) t += ' ' + fmt(mm(offset), 1) + ' mm';
    if (check !== undefined && check !== 'ok') t += ' · sensor ' + check;
    return t;
  }

  function onSample(s) {
    if (s.wall_s === null || s.wall_s === undefined) return;
    const ms = s.wall_s * 1000;
    const d = new Date(ms);
    lastWallMs = ms; lastPerf = performance.now();
    level.push([d, mm(s.level_m), mm(s.setpoint_m)]);
    flow.push([d, lpm(s.flow_m3_s), lpm(s.u_nom_m3_s), lpm(s.u_add_m3_s)]);
    const listed = (s.faults || []).length;
    if (s.delta_hat_m_s !== undefined) {
      hasEstimate = true;
      fault.push([d, mm(s.delta_hat_m_s)]);
      mark(!!at(s, 'fault.detected'), ms);
    } else {
      fault.push([d, listed]);
      mark(listed > 0, ms);
    }
    latency.push([d, orNull(at(s, 'timing.latency_us')), orNull(at(s, 'timing.latency_p99_us')),
                  orNull(at(s, 'timing.latency_max_us'))]);
    extend(segments, 'state', s.state, ms);
    api.samples++; api.up = true; api.state = s.state; api.latest = s;
    const faultText = listed ? ' · faults: ' + s.faults.join(', ') : '';
    const row = STATES.get(s.state);
    const title = row && row.latched ? 'latched: held until `tankctl acknowledge`'
      : row && row.fault && row.flow === 'zero' ? 'pump flow 0 (safe state)' : '';
    setBadge(row && row.latched ? s.state + ' · latched' : s.state, s.state, title);
    $('mode').textContent = s.mode;
    $('diagnosis').textContent = diagnosisText(s);
    $('readout').textContent = 'level ' + fmt(mm(s.level_m), 1) + ' mm · setpoint ' + fmt(mm(s.setpoint_m), 1) +
      ' mm · flow ' + fmt(lpm(s.flow_m3_s), 3) + ' L/min' + faultText;
    dirty = true;
  }

  function onStatus(s) {
    api.statuses++;
    const ms = s.wall_s * 1000;
    lastWallMs = ms; lastPerf = performance.now();
    if (s.up) { dirty = true; return; }
    api.up = false; api.state = null; api.reason = s.reason;
    gap(ms);
    extend(segments, 'state', DOWN, ms);
    mark(false, ms);
    setBadge('tankd not running', DOWN, s.reason);
    $('readout').textContent = s.reason;
    dirty = true;
  }

  function trim(from) {
    for (const a of [level, flow, fault, latency]) {
      let n = 0;
      while (n < a.length - 1 && a[n + 1][0].getTime() < from) n++;
      if (n > 0) a.splice(0, n);
    }
    segments = segments.filter((g) => g.t1 >= from);
    marks = marks.filter((m) => m.open || m.t1 >= from);
  }

  function shade(canvas, area, g) {
    canvas.fillStyle = 'rgba(198, 40, 40, 0.16)';
    for (const m of marks) {
      const x0 = g.toDomXCoord(m.t0), x1 = g.toDomXCoord(m.open ? nowMs() : m.t1);
      if (x1 >= area.x && x0 <= area.x + area.w) canvas.fillRect(x0, area.y, Math.max(x1 - x0, 2), area.h);
    }
  }

  function makeGraph(id, data, labels, colors, extra) {
    if (typeof Dygraph === 'undefined') return null;
    const opts = Object.assign({
      labels: labels, colors: colors, legend: 'always', strokeWidth: 1.6, connectSeparatedPoints: false,
      drawGapEdgePoints: true, labelsKMB: false, digitsAfterDecimal: 3, axisLabelFontSize: 12, xRangePad: 4,
      axes: { x: { axisLabelFormatter: (d) => d.toTimeString().slice(0, 8) } },
    }, extra || {});
    return new Dygraph($(id), data, opts);
  }

  function drawTimeline(from, to) {
    const c = $('timeline');
    const w = c.clientWidth, h = c.clientHeight;
    if (c.width !== w) c.width = w;
    if (c.height !== h) c.height = h;
    const ctx = c.getContext('2d');
    ctx.clearRect(0, 0, w, h);
    ctx.fillStyle = '#eceff3';
    ctx.fillRect(0, 0, w, h);
    const x = (ms) => ((ms - from) / (to - from)) * w;
    ctx.font = '12px system-ui, sans-serif';
    ctx.textBaseline = 'middle';
    segments.forEach((g, i) => {
      const end = i + 1 < segments.length ? segments[i + 1].t0 : (g.state === DOWN ? nowMs() : g.t1);
      const x0 = Math.max(0, x(g.t0)), x1 = Math.min(w, x(end));
      if (x1 <= 0 || x0 >= w) return;
      ctx.fillStyle = stateColour(g.state) || '#999';
      ctx.fillRect(x0, 0, Math.max(x1 - x0, 1), h);
      const label = g.state === DOWN ? 'tankd not running' : g.state;
      if (x1 - x0 > ctx.measureText(label).width + 8) {
        ctx.fillStyle = '#fff';
        ctx.fillText(label, x0 + 4, h / 2);
      }
    });
  }

  function render() {
    const now = nowMs();
    const stale = lastWallMs !== null && performance.now() - lastPerf > STALE_MS;
    if (stale && api.up !== false) setBadge('no data', 'stale', 'nothing from tank-monitor for ' + STALE_MS / 1000 + ' s');
    if (!dirty && !stale) { drawTimeline(now - windowMs, now); return; }
    dirty = false;
    const from = now - windowMs;
    trim(from);
    const win = [from, now];
    if (level.length) {
      if (!graphs.level) {
        graphs.level = makeGraph('plot-level', level, ['time', 'level', 'setpoint'], ['#1f77b4', '#999999'],
                                 { ylabel: 'mm' });
        graphs.flow = makeGraph('plot-flow', flow, ['time', 'flow', 'u_nom', 'u_add'],
                                ['#2e9e4f', '#1f77b4', '#e07b00'], { ylabel: 'L/min' });
        graphs.fault = makeGraph('plot-fault', fault, ['time', 'estimate'], ['#c62828'],
                                 { underlayCallback: shade, ylabel: '' });
        graphs.latency = makeGraph('plot-latency', latency, ['time', 'sampled', 'p99', 'max'],
                                   ['#1f77b4', '#e07b00', '#c62828'], { ylabel: 'µs', logscale: true });
      }
      if (graphs.level) {
        graphs.level.updateOptions({ file: level, dateWindow: win });
        // The flow's axis is the pump's range (what was commanded), so that a
        // large unsaturated u_nom or u_add does not flatten the flow itself.
        let top = 0;
        for (const r of flow) if (r[1] !== null && r[1] > top) top = r[1];
        graphs.flow.updateOptions({ file: flow, dateWindow: win, valueRange: [-0.05 * (top || 1), 1.25 * (top || 1)] });
        graphs.fault.updateOptions({
          file: fault, dateWindow: win,
          labels: ['time', hasEstimate ? 'delta_hat (mm/s)' : 'faults listed'],
          stepPlot: !hasEstimate,
        });
        graphs.latency.updateOptions({ file: latency, dateWindow: win });
      }
      $('fault-note').textContent = hasEstimate
        ? 'delta_hat in mm/s (the observer\'s fault estimate); shaded: fault detected'
        : 'no fault estimate in this tankd\'s telemetry: the number of faults it lists (the sim driver\'s are ground truth); shaded: any listed';
    }
    drawTimeline(from, now);
  }

  // The legend: the state that lets the law's flow through, the other states that are not faults, the faults
  // (each group in the table's order), then tankd not running.
  function legend() {
    const rank = (s) => (s.fault ? 2 : s.flow === 'requested' ? 0 : 1);
    const names = [...NAMES.safety_states].sort((a, b) => rank(a) - rank(b)).map((s) => s.name).concat([DOWN]);
    $('timeline-legend').innerHTML = '';
    for (const n of names) {
      const span = document.createElement('span');
      const i = document.createElement('i');
      i.style.background = stateColour(n);
      span.appendChild(i);
      span.appendChild(document.createTextNode(n === DOWN ? 'tankd not running' : n));
      $('timeline-legend').appendChild(span);
    }
  }

  function connect() {
    const es = new EventSource('/events');
    es.addEventListener('open', () => {
      api.opens++;
      reset();
      $('conn').textContent = 'live from tank-monitor';
    });
    es.addEventListener('error', () => {
      $('conn').textContent = 'tank-monitor unreachable: reconnecting';
      if (es.readyState === EventSource.CLOSED) setTimeout(connect, 2000);
    });
    es.addEventListener('config', (e) => {
      const c = JSON.parse(e.data);
      windowMs = c.window_s * 1000;
      $('window').textContent = 'window ' + c.window_s / 60 + ' min, ' + c.events_hz + ' Hz';
      $('version').textContent = 'tank-monitor ' + c.version;
    });
    es.addEventListener('sample', (e) => onSample(JSON.parse(e.data)));
    es.addEventListener('status', (e) => onStatus(JSON.parse(e.data)));
  }

  document.addEventListener('DOMContentLoaded', () => {
    legend();
    if (typeof Dygraph === 'undefined') {
      for (const id of ['plot-level', 'plot-flow', 'plot-fault', 'plot-latency']) {
        $(id).textContent = 'dygraphs is missing on the monitor\'s host (Debian package libjs-dygraphs)';
      }
    }
    connect();
    setInterval(render, 250);
  });
})();
