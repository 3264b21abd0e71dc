// ypsrig operator station: renders the server's one state document
// (/api/state, then every WebSocket message of /api/events) and sends the
// operator's commands. Plain ES module, no dependencies, CSP-clean: no inline
// script or style, no eval, no style attributes (classes and the hidden
// attribute only). API: docs in notes/station-api.md, server in rig/station/.

const TOKEN_KEY = 'ypsrig.token';       // sessionStorage: gone with the tab
const OPERATOR_KEY = 'ypsrig.operator'; // localStorage: kept for the shift
const RECONNECT_MIN_MS = 250;
const RECONNECT_MAX_MS = 5000;

const $ = (id) => document.getElementById(id);

let state = null;       // the last state document received
let lastSeq = -1;       // seq of the last WebSocket state rendered
let shownPromptId = null;
let startPending = false;
let lastHistoryKey = '';
let lastProcedureKey = '';
let wasRunning = false;

// Test hooks (read by tests/station): how many states were drawn, how long
// each WebSocket message took to draw, and, when the server stamps its
// messages (t_ms, Unix ms), the delay from its change to the drawn page.
const LATENCIES_KEPT = 2000;
window.ypsrigStation = {renders: 0, lastSeq: -1, lastState: null, latenciesMs: [], drawMs: []};

// ---------- commands ----------

function token() { return sessionStorage.getItem(TOKEN_KEY) || ''; }

async function post(path, body) {
  const headers = {'Content-Type': 'application/json'};
  if (state && state.csrf) headers['X-Ypsrig-Csrf'] = state.csrf;
  if (token()) headers['Authorization'] = 'Bearer ' + token();
  let response;
  try {
    response = await fetch(path, {method: 'POST', headers, body: JSON.stringify(body || {}),
                                  credentials: 'same-origin', cache: 'no-store'});
  } catch (e) {
    return {ok: false, status: 0, error: 'the station does not answer (' + e.message + ')'};
  }
  let payload = {};
  try { payload = await response.json(); } catch (e) { payload = {}; }
  if (response.status === 401) {
    sessionStorage.removeItem(TOKEN_KEY);
    showTokenView(payload.error || 'The token was refused. Enter the station token.');
  }
  return {ok: response.ok, status: response.status, field: payload.field,
          error: payload.error || (response.ok ? '' : 'HTTP ' + response.status)};
}

function selectedProcedure() {
  if (!state || !state.procedures || state.procedures.length === 0) return null;
  const name = $('procedure').value;
  return state.procedures.find((p) => p.name === name) || state.procedures[0];
}

// The pattern is the procedure's ECMAScript regex; the server checks too.
function serialProblem(serial, procedure) {
  if (serial === '') return 'Scan or type the serial number.';
  if (procedure && procedure.serial_pattern) {
    let re;
    try { re = new RegExp(procedure.serial_pattern); } catch (e) { return ''; }
    if (!re.test(serial)) return `Serial '${serial}' does not match ${procedure.serial_pattern}`;
  }
  return '';
}

async function onStart(event) {
  event.preventDefault();
  if (startPending) return;
  const serialInput = $('serial');
  const serial = serialInput.value.trim();
  const operator = $('operator').value.trim();
  const procedure = selectedProcedure();
  setText('serial-error', '');
  const problem = serialProblem(serial, procedure);
  if (problem) {
    setText('serial-error', problem);
    serialInput.setAttribute('aria-invalid', 'true');
    serialInput.select();
    serialInput.focus();
    return;
  }
  serialInput.removeAttribute('aria-invalid');
  if (operator === '') {
    setText('serial-error', 'Enter the operator name or badge.');
    $('operator').focus();
    return;
  }
  localStorage.setItem(OPERATOR_KEY, operator);
  startPending = true;
  $('start').disabled = true;
  const r = await post('/api/start', {serial, operator, procedure: procedure ? procedure.name : ''});
  startPending = false;
  $('start').disabled = false;
  if (!r.ok) {
    setText('serial-error', r.error);
    const field = r.field === 'operator' ? $('operator') : serialInput;
    if (r.field === 'serial') serialInput.setAttribute('aria-invalid', 'true');
    field.select();
    field.focus();
    return;
  }
  serialInput.value = '';
}

async function onStop() {
  setText('run-error', '');
  const r = await post('/api/stop', {});
  if (!r.ok) setText('run-error', r.error);
}

function onAbort() {
  setText('run-error', '');
  const dialog = $('abort-dialog');
  dialog.returnValue = '';
  dialog.showModal();
  $('abort-keep').focus();
}

async function onAbortClosed() {
  if ($('abort-dialog').returnValue !== 'abort') {
    $('stop').focus();
    return;
  }
  const r = await post('/api/abort', {confirm: true});
  if (!r.ok) setText('run-error', r.error);
}

// ---------- prompts ----------

// Which answer Escape gives: an explicit cancel-like choice, else none.
function escapeChoice(choices) {
  const cancel = choices.find((c) => /^(cancel|no|abort|stop)$/i.test(c));
  return cancel || null;
}

function openPrompt(prompt) {
  const dialog = $('prompt-dialog');
  shownPromptId = prompt.id;
  setText('prompt-text', prompt.text || '');
  setText('prompt-error', '');
  const choices = Array.isArray(prompt.choices) ? prompt.choices : [];
  const wantsText = choices.length === 0 || !!prompt.pattern || !!prompt.input;
  const input = $('prompt-input');
  $('prompt-input-field').hidden = !wantsText;
  input.value = '';
  const box = $('prompt-choices');
  box.replaceChildren();
  const buttons = choices.length > 0 ? choices : ['OK'];
  buttons.forEach((choice, i) => {
    const b = document.createElement('button');
    b.type = 'button';
    b.className = i === 0 ? 'btn btn-primary' : 'btn';
    b.textContent = choice;
    b.dataset.answer = choice;
    b.addEventListener('click', () => answerPrompt(choice));
    box.appendChild(b);
  });
  const esc = escapeChoice(buttons);
  setText('prompt-enter-hint', wantsText ? 'send the answer' : buttons[0]);
  setText('prompt-escape-hint', esc || 'nothing (an answer is needed)');
  if (!dialog.open) dialog.showModal();
  (wantsText ? input : box.firstElementChild).focus();
}

function closePrompt() {
  shownPromptId = null;
  const dialog = $('prompt-dialog');
  if (dialog.open) dialog.close();
}

async function answerPrompt(choice) {
  if (shownPromptId === null) return;
  const input = $('prompt-input');
  let answer = choice;
  if (!$('prompt-input-field').hidden && (choice === undefined || choice === null)) {
    answer = input.value.trim();
    const p = state && state.run && state.run.prompt;
    if (p && p.pattern) {
      let re = null;
      try { re = new RegExp(p.pattern); } catch (e) { re = null; }
      if (re && !re.test(answer)) {
        setText('prompt-error', `'${answer}' does not match ${p.pattern}`);
        input.select();
        return;
      }
    }
  } else if (!$('prompt-input-field').hidden && choice !== undefined) {
    // A text prompt's buttons: the first sends the typed text.
    const first = $('prompt-choices').firstElementChild;
    if (first && first.dataset.answer === choice) answer = input.value.trim() || choice;
  }
  const id = shownPromptId;
  const r = await post('/api/prompt', {id, answer});
  if (!r.ok) {
    setText('prompt-error', r.error);
    return;
  }
  if (shownPromptId === id) closePrompt();
  $('stop').focus();
}

function onPromptKey(event) {
  if (event.key === 'Enter') {
    // Enter on a focused choice button answers that choice; elsewhere the first.
    event.preventDefault();
    const t = event.target;
    if (t instanceof HTMLButtonElement && t.dataset.answer !== undefined) {
      answerPrompt(t.dataset.answer);
    } else if (!$('prompt-input-field').hidden) {
      answerPrompt(null);
    } else {
      const first = $('prompt-choices').firstElementChild;
      if (first) answerPrompt(first.dataset.answer);
    }
  }
}

function onPromptCancel(event) {
  // Escape: never just close the dialog (the run would wait unseen).
  event.preventDefault();
  const buttons = [...$('prompt-choices').children].map((b) => b.dataset.answer);
  const esc = escapeChoice(buttons);
  if (esc) answerPrompt(esc);
}

// ---------- token ----------

function showTokenView(message) {
  $('token-view').hidden = false;
  setText('token-error', message || '');
  $('token').focus();
}

function onToken(event) {
  event.preventDefault();
  const value = $('token').value.trim();
  if (value === '') {
    setText('token-error', 'Enter the token.');
    return;
  }
  sessionStorage.setItem(TOKEN_KEY, value);
  $('token').value = '';
  $('token-view').hidden = true;
  setText('token-error', '');
  $('serial').focus();
}

// ---------- rendering ----------

function setText(id, text) {
  const el = $(id);
  if (el.textContent !== text) el.textContent = text;
}

function el(tag, className, text) {
  const e = document.createElement(tag);
  if (className) e.className = className;
  if (text !== undefined) e.textContent = text;
  return e;
}

function formatSeconds(s) {
  if (s === null || s === undefined || !isFinite(s)) return '–';
  const total = Math.max(0, Math.round(s));
  if (total < 60) return `${total} s`;
  const m = Math.floor(total / 60);
  const rest = total % 60;
  return rest === 0 ? `${m} min` : `${m} min ${rest} s`;
}

function formatAge(days) {
  if (days === null || days === undefined || !isFinite(days)) return '';
  if (days < 1) return `${Math.round(days * 24)} h old`;
  return `${days.toFixed(days < 10 ? 1 : 0)} days old`;
}

function formatTime(utc) {
  if (!utc) return '';
  const d = new Date(utc);
  if (isNaN(d.getTime())) return utc;
  const time = d.toLocaleTimeString(undefined, {hour: '2-digit', minute: '2-digit', hourCycle: 'h23'});
  if (d.toDateString() === new Date().toDateString()) return time;
  return `${d.toLocaleDateString(undefined, {month: 'short', day: 'numeric'})} ${time}`;
}

function renderHeader(s) {
  setText('station-id', s.station || 'station');
  setText('brand', s.version ? `ypsrig ${s.version}` : 'ypsrig');
  document.title = `${s.station || 'ypsrig'} · ypsrig station`;
  setText('rig-name', (s.rig && (s.rig.name || s.rig.path)) || '–');
  const cal = s.calibration;
  const calEl = $('calibration');
  calEl.classList.toggle('warn', !cal);
  if (!cal) {
    setText('calibration', 'none (rig file\'s sensor)');
  } else {
    const name = (cal.path || '').split('/').pop();
    setText('calibration', `${name} · ${formatAge(cal.age_days)}`.replace(/ · $/, ''));
    calEl.title = `${cal.path || ''}\ncreated ${cal.created_utc || '?'}\nsha256 ${cal.sha256 || '?'}`;
  }
  const list = $('devices');
  const devices = Array.isArray(s.devices) ? s.devices : [];
  const key = JSON.stringify(devices);
  if (list.dataset.key !== key) {
    list.dataset.key = key;
    list.replaceChildren(...devices.map((d) => {
      const up = d.state === 'up';
      const li = el('li', 'device ' + (up ? 'device-up' : 'device-down'));
      li.appendChild(el('span', 'device-dot'));
      li.appendChild(el('span', 'device-name', d.name));
      li.appendChild(el('span', 'device-state', up ? 'up' : 'DOWN'));
      if (d.detail) li.title = d.detail;
      return li;
    }));
  }
}

function renderProcedures(s) {
  const procs = Array.isArray(s.procedures) ? s.procedures : [];
  const key = JSON.stringify(procs);
  if (key === lastProcedureKey) return;
  lastProcedureKey = key;
  const select = $('procedure');
  const previous = select.value;
  select.replaceChildren(...procs.map((p) => {
    const o = el('option', '', p.name);
    o.value = p.name;
    return o;
  }));
  if (procs.some((p) => p.name === previous)) select.value = previous;
  $('procedure-field').hidden = procs.length < 2;
  renderSerialHint();
}

function renderSerialHint() {
  const p = selectedProcedure();
  setText('serial-hint', p && p.serial_pattern ? `Format: ${p.serial_pattern}` : '');
}

const OUTCOME_CLASS = {PASS: 'pass', FAIL: 'fail', ERROR: 'error', ABORTED: 'aborted'};

function renderVerdict(s) {
  const v = s.verdict;
  const box = $('verdict');
  const running = !!(s.run && s.run.state !== 'finished');
  if (!v || running) {
    box.hidden = true;
    return;
  }
  box.hidden = false;
  box.className = 'verdict verdict-' + (OUTCOME_CLASS[v.outcome] || 'error');
  setText('verdict-word', v.outcome || '?');
  setText('verdict-unit', [v.serial, v.run_id != null ? `run ${v.run_id}` : '']
                              .filter(Boolean).join(' · '));
  const failing = Array.isArray(v.failing) ? v.failing : [];
  // The message is the run's first problem: said again by the list when it names them.
  setText('verdict-message', failing.length > 0 ? '' : v.message || '');
  const key = JSON.stringify(failing);
  const list = $('verdict-failing');
  if (list.dataset.key !== key) {
    list.dataset.key = key;
    list.replaceChildren(...failing.map((f) => {
      const li = el('li');
      li.appendChild(el('strong', '', f.measurement || '?'));
      const value = typeof f.value === 'number' ? Number(f.value.toPrecision(4)) : f.value;
      const unit = f.unit ? ' ' + f.unit : '';
      if (value !== undefined && value !== null) li.appendChild(document.createTextNode(` ${value}${unit}`));
      if (f.limit) li.appendChild(el('span', 'failing-limit', ` (limit ${f.limit}${unit})`));
      if (f.step) li.appendChild(el('span', 'failing-step', ` in ${f.step}`));
      return li;
    }));
  }
}

const POSE_KINDS = new Set(['measure', 'register', 'calibrate']);
const STEP_LABEL = {pending: 'waiting', running: 'running', pass: 'PASS', fail: 'FAIL',
                    error: 'ERROR', skipped: 'skipped', aborted: 'ABORTED'};

function renderRun(s) {
  const run = s.run;
  setText('run-serial', run.serial || '');
  setText('run-meta', [run.procedure, run.operator ? `operator ${run.operator}` : '',
                       run.started_utc ? `started ${formatTime(run.started_utc)}` : '',
                       run.state === 'stopping' ? 'stopping…' : '']
                          .filter(Boolean).join(' · '));
  const steps = Array.isArray(run.steps) ? run.steps : [];
  const list = $('steps');
  const key = JSON.stringify(steps) + '|' + run.current_step;
  if (list.dataset.key !== key) {
    list.dataset.key = key;
    list.replaceChildren(...steps.map((st, i) => {
      const li = el('li', 'step step-' + (st.state || 'pending'));
      if (i === run.current_step && st.state === 'running') li.setAttribute('aria-current', 'step');
      li.appendChild(el('span', 'step-name', st.name));
      li.appendChild(el('span', 'step-kind', st.kind || ''));
      li.appendChild(el('span', 'step-state', STEP_LABEL[st.state] || st.state || ''));
      return li;
    }));
  }
  const pose = run.pose || {k: 0, n: 0};
  const n = Math.max(0, pose.n || 0);
  const k = Math.min(n, Math.max(0, pose.k || 0));
  setText('pose-k', String(k));
  setText('pose-n', String(n));
  const bar = $('pose-progress');
  bar.max = n > 0 ? n : 1;
  bar.value = n > 0 ? k : 0;
  const current = steps[run.current_step];
  setText('pose-label', current ? `${current.name}: pose` : 'Pose');
  // Pose progress belongs to the steps that visit poses; the server keeps
  // the last one's k of n through a prompt or a homing step.
  const posed = n > 0 && (!current || POSE_KINDS.has(current.kind));
  $('pose').hidden = !posed;
  setText('step-now', current ? `${current.name} (${current.kind || 'step'})` : '');
  $('step-now').hidden = posed;
  setText('eta', formatSeconds(run.eta_s));
  setText('activity', run.activity || 'idle');
  $('stop').disabled = run.state !== 'running';
  $('abort').disabled = run.state === 'finished';
  renderPlot(run);
  if (run.prompt && run.prompt.id !== undefined) {
    if (run.prompt.id !== shownPromptId) openPrompt(run.prompt);
  } else if (shownPromptId !== null) {
    closePrompt();
  }
}

const SVG_NS = 'http://www.w3.org/2000/svg';
const PLOT = {w: 520, h: 270, left: 44, right: 10, top: 14, bottom: 30};

function svg(tag, attrs, text) {
  const e = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
  if (text !== undefined) e.textContent = text;
  return e;
}

function niceStep(range) {
  const raw = range / 4;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const f = raw / mag;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * mag;
}

// The plot is redrawn at most every PLOT_MIN_INTERVAL_MS (a long step sends
// thousands of poses at 20 states a second); the last state is always drawn.
const PLOT_MIN_INTERVAL_MS = 250;
const DENSE_POINTS = 150;
let lastPlotMs = -Infinity;
let plotTimer = null;
let plotPending = null;

function renderPlot(run) {
  plotPending = run;
  const wait = lastPlotMs + PLOT_MIN_INTERVAL_MS - performance.now();
  if (wait > 0) {
    if (plotTimer === null) {
      plotTimer = setTimeout(() => {
        plotTimer = null;
        renderPlot(plotPending);
      }, wait);
    }
    return;
  }
  lastPlotMs = performance.now();
  drawPlot(run);
}

function drawPlot(run) {
  const errors = (Array.isArray(run.errors) ? run.errors : [])
                     .filter((e) => typeof e.position_mm === 'number' && isFinite(e.position_mm));
  const limit = run.limits && typeof run.limits.position_mm === 'number' ? run.limits.position_mm
                                                                        : null;
  const plot = $('plot');
  const key = JSON.stringify([errors, limit]);
  if (plot.dataset.key === key) return;
  plot.dataset.key = key;
  const children = [];
  const x0 = PLOT.left, x1 = PLOT.w - PLOT.right, y0 = PLOT.h - PLOT.bottom, y1 = PLOT.top;
  const maxValue = Math.max(limit !== null ? limit * 1.25 : 0,
                            ...errors.map((e) => e.position_mm * 1.1), 0.01);
  const count = Math.max(errors.length, 10);
  const xs = (i) => x0 + ((i + 0.5) / count) * (x1 - x0);
  const ys = (v) => y0 - (Math.min(v, maxValue) / maxValue) * (y0 - y1);
  const step = niceStep(maxValue);
  for (let v = 0; v <= maxValue + 1e-12; v += step) {
    children.push(svg('line', {x1: x0, x2: x1, y1: ys(v), y2: ys(v), class: 'grid'}));
    children.push(svg('text', {x: x0 - 6, y: ys(v) + 4, class: 'tick', 'text-anchor': 'end'},
                      Number(v.toPrecision(3)).toString()));
  }
  children.push(svg('line', {x1: x0, x2: x0, y1: y0, y2: y1, class: 'axis'}));
  children.push(svg('line', {x1: x0, x2: x1, y1: y0, y2: y0, class: 'axis'}));
  // Step boundaries: a thin separator and the step's name where it begins.
  let previousStep = null;
  errors.forEach((e, i) => {
    if (e.step !== previousStep) {
      const x = x0 + (i / count) * (x1 - x0);
      if (i > 0) children.push(svg('line', {x1: x, x2: x, y1: y0, y2: y1, class: 'sep'}));
      children.push(svg('text', {x: x + 4, y: y0 + 18, class: 'tick'}, e.step || ''));
      previousStep = e.step;
    }
  });
  if (limit !== null) {
    children.push(svg('line', {x1: x0, x2: x1, y1: ys(limit), y2: ys(limit), class: 'limit'}));
    children.push(svg('text', {x: x1 - 4, y: ys(limit) - 6, class: 'limit-label',
                               'text-anchor': 'end'}, `limit ${limit} mm`));
  }
  // Up to DENSE_POINTS poses: a trace and one circle (with its tooltip) per
  // pose; beyond, two paths of round dots (in and over the limit), so a
  // step of thousands of poses stays two elements.
  if (errors.length <= DENSE_POINTS) {
    if (errors.length > 1) {
      const d = errors.map((e, i) => `${i === 0 ? 'M' : 'L'}${xs(i).toFixed(1)},${ys(e.position_mm).toFixed(1)}`)
                    .join(' ');
      children.push(svg('path', {d, class: 'trace'}));
    }
    errors.forEach((e, i) => {
      const over = limit !== null && e.position_mm > limit;
      const c = svg('circle', {cx: xs(i), cy: ys(e.position_mm), r: over ? 6 : 4.5,
                               class: over ? 'point point-over' : 'point'});
      c.appendChild(svg('title', {}, `${e.step || ''} pose ${e.pose}: ${e.position_mm.toFixed(3)} mm`));
      children.push(c);
    });
  } else {
    const dots = {in: [], over: []};
    errors.forEach((e, i) => {
      const over = limit !== null && e.position_mm > limit;
      dots[over ? 'over' : 'in'].push(`M${xs(i).toFixed(1)},${ys(e.position_mm).toFixed(1)}h0`);
    });
    if (dots.in.length) children.push(svg('path', {d: dots.in.join(''), class: 'dots'}));
    if (dots.over.length) children.push(svg('path', {d: dots.over.join(''), class: 'dots dots-over'}));
  }
  if (errors.length === 0) {
    children.push(svg('text', {x: (x0 + x1) / 2, y: (y0 + y1) / 2, class: 'empty',
                               'text-anchor': 'middle'}, 'no measured pose yet'));
  }
  plot.replaceChildren(...children);
}

function renderHistory(s) {
  const history = Array.isArray(s.history) ? s.history : [];
  const key = JSON.stringify(history);
  if (key === lastHistoryKey) return;
  lastHistoryKey = key;
  const body = $('history').tBodies[0];
  const labels = [['html', 'Report'], ['json', 'JSON'], ['junit', 'JUnit'],
                  ['certificate', 'Certificate']];
  body.replaceChildren(...history.map((h) => {
    const tr = el('tr');
    tr.appendChild(el('td', 'num', String(h.run_id)));
    const serial = el('td', 'serial');
    serial.appendChild(el('span', 'serial-text', h.serial || ''));
    serial.appendChild(el('span', 'sub', [formatTime(h.started_utc), h.operator]
                                             .filter(Boolean).join(' · ')));
    tr.appendChild(serial);
    const outcome = el('td');
    outcome.appendChild(el('span', 'badge badge-' + (OUTCOME_CLASS[h.outcome] || 'running'),
                           h.outcome || 'running'));
    tr.appendChild(outcome);
    const links = el('td', 'links');
    for (const [k, label] of labels) {
      const href = h.links && h.links[k];
      if (!href) continue;
      const a = el('a', '', label);
      a.href = href;
      a.setAttribute('aria-label', `${label} of run ${h.run_id} (${h.serial || ''})`);
      if (k === 'html') a.target = '_blank';
      a.rel = 'noopener';
      links.appendChild(a);
    }
    tr.appendChild(links);
    return tr;
  }));
  $('history-empty').hidden = history.length > 0;
}

function render(s) {
  state = s;
  renderHeader(s);
  renderProcedures(s);
  const running = !!(s.run && s.run.state !== 'finished');
  $('run-view').hidden = !running;
  $('start-view').hidden = running;
  if (running) {
    renderRun(s);
  } else if (shownPromptId !== null) {
    closePrompt();
  }
  if (!running) {
    const dialog = $('abort-dialog');
    if (dialog.open) dialog.close();
  }
  renderVerdict(s);
  renderHistory(s);
  if (s.auth_required && !token()) {
    if ($('token-view').hidden) showTokenView('');
  } else if (!s.auth_required) {
    $('token-view').hidden = true;
  }
  // Focus follows the operator's next action: the run's Stop while it
  // runs, the serial box for the next unit when it ends.
  const active = document.activeElement;
  if (running && !wasRunning) {
    if (!$('prompt-dialog').open && (!active || active === document.body ||
                                     $('start-view').contains(active))) {
      $('stop').focus();
    }
  } else if (!running && (wasRunning || !active || active === document.body)) {
    if ($('token-view').hidden) $('serial').focus();
  }
  wasRunning = running;
  const hook = window.ypsrigStation;
  hook.renders += 1;
  hook.lastState = s;
}

// ---------- connection ----------

function setLink(up, text) {
  const link = $('link');
  link.className = 'link ' + (up ? 'link-up' : 'link-down');
  setText('link', text);
}

let reconnectMs = RECONNECT_MIN_MS;

async function fetchState() {
  try {
    const r = await fetch('/api/state', {cache: 'no-store'});
    if (r.ok) {
      const s = await r.json();
      if (lastSeq < 0) render(s);
    }
  } catch (e) {
    // The WebSocket's reconnect reports the outage.
  }
}

function connect() {
  const scheme = location.protocol === 'https:' ? 'wss:' : 'ws:';
  const ws = new WebSocket(`${scheme}//${location.host}/api/events`);
  ws.addEventListener('open', () => {
    reconnectMs = RECONNECT_MIN_MS;
    setLink(true, 'live');
  });
  ws.addEventListener('message', (event) => {
    let message;
    try { message = JSON.parse(event.data); } catch (e) { return; }
    if (!message || message.type !== 'state' || !message.state) return;
    // A new connection restarts the server's numbering: accept any seq
    // after a reconnect (lastSeq was reset), skip only stale ones.
    if (typeof message.seq === 'number') {
      if (message.seq <= lastSeq) return;
      lastSeq = message.seq;
      window.ypsrigStation.lastSeq = message.seq;
    }
    const t0 = performance.now();
    render(message.state);
    const drawn = window.ypsrigStation.drawMs;
    drawn.push(performance.now() - t0);
    if (drawn.length > LATENCIES_KEPT) drawn.shift();
    if (typeof message.t_ms === 'number') {
      const l = window.ypsrigStation.latenciesMs;
      l.push(Date.now() - message.t_ms);
      if (l.length > LATENCIES_KEPT) l.shift();
    }
  });
  ws.addEventListener('close', () => {
    setLink(false, `reconnecting in ${formatSeconds(reconnectMs / 1000)}…`);
    lastSeq = -1;
    const wait = reconnectMs;
    reconnectMs = Math.min(RECONNECT_MAX_MS, reconnectMs * 2);
    setTimeout(connect, wait);
  });
}

function init() {
  $('start-form').addEventListener('submit', onStart);
  $('stop').addEventListener('click', onStop);
  $('abort').addEventListener('click', onAbort);
  $('abort-dialog').addEventListener('close', onAbortClosed);
  $('prompt-dialog').addEventListener('keydown', onPromptKey);
  $('prompt-dialog').addEventListener('cancel', onPromptCancel);
  $('token-form').addEventListener('submit', onToken);
  $('procedure').addEventListener('change', renderSerialHint);
  $('serial').addEventListener('input', () => {
    $('serial').removeAttribute('aria-invalid');
    setText('serial-error', '');
  });
  $('operator').value = localStorage.getItem(OPERATOR_KEY) || '';
  $('serial').focus();
  fetchState();
  connect();
}

init();
