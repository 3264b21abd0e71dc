// The operator station in a real browser: `ypsrig station serve` on the sim
// rig, the page (rig/station/assets/) in Debian's Chromium driven by
// playwright-core. Run by ctest -L station (tests/station/CMakeLists.txt):
//   node --test tests/station/station.test.mjs
// Environment: YPSRIG (the binary), CHROMIUM, STATION_SCREENSHOTS (folder).
import {after, before, describe, test} from 'node:test';
import assert from 'node:assert/strict';
import {mkdtempSync, rmSync} from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import {
  RUN_END_MS, UI_MS, YPSRIG, expectRefusal, freePort, getState, launchBrowser, modbusRead,
  openPage, printTimings, procedure, rawRequest, record, rig, screenshot, startModbusSim,
  startStation, summarize, waitState, writeModbusRig, writeToken,
} from './harness.mjs';

const QUICK = procedure('quick.yaml');    // station-quick: 3 poses
const PROMPT = procedure('prompt.yaml');  // station-prompt: a prompt between two poses
const SLOW = procedure('slow.yaml');      // station-slow: 200 poses, stopped mid-run
const UNCALIBRATED = procedure('uncalibrated.yaml');  // station-uncalibrated: FAILs

// Chromium logs every 4xx answer to fetch() as a console error; the tests
// provoke those on purpose. Anything else on the console fails the test
// (CSP violations, script errors).
const EXPECTED_CONSOLE = /Failed to load resource: the server responded with a status of 4\d\d/;
function assertCleanConsole(problems) {
  assert.deepEqual(problems.filter((p) => !EXPECTED_CONSOLE.test(p)), []);
}

const serialBox = (page) => page.getByRole('textbox', {name: 'Serial number', exact: true});
const verdict = (page) => page.locator('#verdict[role="status"]');

async function isFocused(locator) {
  return locator.evaluate((el) => el === document.activeElement);
}

// Fills the start view (mouse-free) and presses Enter in the serial box.
async function scan(page, {serial, operator = 'ana', procedureName = null}) {
  if (procedureName) await page.selectOption('#procedure', procedureName);
  await page.fill('#operator', operator);
  await serialBox(page).fill(serial);
  await serialBox(page).press('Enter');
}

async function waitVerdict(page, outcome, serial) {
  await verdict(page).filter({hasText: outcome}).filter({hasText: serial})
      .waitFor({state: 'visible', timeout: RUN_END_MS});
  assert.equal(await page.locator('#verdict-word').textContent(), outcome);
}

async function historyRow(page, serial) {
  const row = page.locator('#history tbody tr').filter({hasText: serial});
  await row.first().waitFor({state: 'visible'});
  return row.first();
}

const flows = [];  // names of the flows run, printed with the timings

// One station and one browser for a suite; the station must exit cleanly on
// SIGTERM at the end (a sanitizer report or a hang fails the suite).
function useStation(options, startTiming = null) {
  const ctx = {station: null, browser: null};
  before(async () => {
    ctx.station = await startStation(options);
    if (startTiming) record(startTiming, ctx.station.startMs);
    ctx.browser = await launchBrowser();
  });
  after(async () => {
    if (ctx.browser) await ctx.browser.close();
    if (ctx.station) {
      const exit = await ctx.station.stop();
      assert.ok(exit && (exit.code === 0 || exit.signal === 'SIGTERM'),
                `station exit on SIGTERM: ${JSON.stringify(exit)}\n${ctx.station.output()}`);
    }
  });
  return ctx;
}

describe('station on fixtures/rigs/sim.yaml', () => {
  const ctx = useStation({rigFile: rig('sim.yaml'), procedures: [QUICK, PROMPT]},
                         'server start → /api/state answers');

  test('start view: serial box focused, pattern checked in the page and by the server', async () => {
    const {page, problems, loadMs} = await openPage(ctx.browser.context, ctx.station.url);
    record('page load → first render (cold)', loadMs);
    const box = serialBox(page);
    await box.waitFor();
    assert.ok(await isFocused(box), 'the Serial number box has the focus on load');
    assert.equal(await page.locator('#procedure-field').isVisible(), true,
                 'two procedures: the choice is shown');
    assert.match(await page.locator('#serial-hint').textContent(), /\^YPS-\[0-9\]\{6\}\$/);
    await screenshot(page, 'start');

    const before = await getState(ctx.station.port);
    await page.fill('#operator', 'ana');
    await box.fill('YPS-12');
    await box.press('Enter');
    const alert = page.locator('#serial-error');
    await alert.filter({hasText: 'does not match'}).waitFor();
    assert.equal(await box.getAttribute('aria-invalid'), 'true');
    assert.ok(await isFocused(box), 'focus back in the serial box to scan again');
    const afterBad = await getState(ctx.station.port);
    assert.equal(afterBad.busy, false, 'a serial refused in the page starts nothing');
    assert.equal(afterBad.history.length, before.history.length);

    // The server checks too (a page that skipped the check): 400 naming the field.
    const answer = await page.evaluate(async () => {
      const s = window.ypsrigStation.lastState;
      const r = await fetch('/api/start', {
        method: 'POST', headers: {'Content-Type': 'application/json', 'X-Ypsrig-Csrf': s.csrf},
        body: JSON.stringify({serial: 'YPS-12', operator: 'ana', procedure: 'station-quick'}),
      });
      return {status: r.status, body: await r.json()};
    });
    assert.equal(answer.status, 400);
    assert.equal(answer.body.field, 'serial');
    assert.match(answer.body.error, /YPS-12/);
    assert.equal((await getState(ctx.station.port)).busy, false);
    assertCleanConsole(problems);
    await page.close();
    flows.push('start view + serial pattern (page and server)');
  });

  test('scan → PASS, keyboard only; records linked from the history', async () => {
    const {page, problems, loadMs} = await openPage(ctx.browser.context, ctx.station.url);
    record('page load → first render (warm)', loadMs);
    const serial = 'YPS-000101';
    // Keyboard only: the focus starts in the serial box (asserted above).
    await page.keyboard.press('Tab');
    assert.ok(await isFocused(page.locator('#operator')));
    await page.keyboard.type('ana');
    await page.keyboard.press('Shift+Tab');
    assert.ok(await isFocused(serialBox(page)));
    await page.keyboard.type(serial);  // the barcode scanner's keystrokes...
    const t0 = Date.now();
    await page.keyboard.press('Enter');  // ...and its Enter
    await page.locator('#run-view').filter({hasText: serial}).waitFor({state: 'visible'})
        .catch(() => {});  // a fast run may already be over
    record('Enter → run view shown', Date.now() - t0);
    await waitVerdict(page, 'PASS', serial);
    record('scan → PASS shown (station-quick, 3 poses)', Date.now() - t0);
    await screenshot(page, 'pass');
    assert.ok(await isFocused(serialBox(page)), 'after the verdict the serial box waits for the next unit');

    const s = await getState(ctx.station.port);
    assert.equal(s.verdict.outcome, 'PASS');
    assert.equal(s.verdict.serial, serial);
    assert.equal(s.history[0].serial, serial);
    assert.equal(s.history[0].operator, 'ana', 'the record carries the operator');

    const row = await historyRow(page, serial);
    for (const [label, type] of [['Report', /text\/html/], ['JSON', /application\/json/],
                                 ['JUnit', /xml/]]) {
      const link = row.getByRole('link', {name: new RegExp(`^${label} of run`)});
      const href = await link.getAttribute('href');
      const r = await page.request.get(new URL(href, ctx.station.url).toString());
      assert.equal(r.status(), 200, `${label}: ${href}`);
      assert.match(r.headers()['content-type'], type, `${label}: content type`);
      const body = await r.text();
      assert.ok(body.includes(serial), `${label} (${href}) names the serial`);
    }
    const cert = row.getByRole('link', {name: /^Certificate of run/});
    const pdf = await page.request.get(new URL(await cert.getAttribute('href'), ctx.station.url).toString());
    assert.equal(pdf.status(), 200, 'certificate');
    assert.match(pdf.headers()['content-type'], /application\/pdf/);
    assert.equal((await pdf.body()).subarray(0, 5).toString('latin1'), '%PDF-');
    assertCleanConsole(problems);
    await page.close();
    flows.push('scan → PASS (keyboard only) + history links');
  });

  test('a prompt answered in the page (Escape does not dismiss it, Enter answers)', async () => {
    const {page, problems} = await openPage(ctx.browser.context, ctx.station.url);
    const serial = 'YPS-000102';
    await scan(page, {serial, procedureName: 'station-prompt'});
    const dialog = page.getByRole('dialog');
    const t0 = Date.now();
    await dialog.filter({hasText: 'Close the enclosure door'}).waitFor({state: 'visible',
                                                                          timeout: RUN_END_MS});
    record('start → prompt dialog shown', Date.now() - t0);
    assert.ok(await page.evaluate(() => !!document.activeElement.closest('dialog[open]')),
              'the focus is in the dialog');
    await screenshot(page, 'prompt');
    await page.keyboard.press('Escape');
    await page.waitForTimeout(300);  // would the dialog close, it would be within a frame or two
    assert.ok(await dialog.isVisible(), 'Escape without a cancel choice leaves the prompt open');
    const input = page.locator('#prompt-input');
    if (await input.isVisible()) await page.keyboard.type('closed');
    const t1 = Date.now();
    await page.keyboard.press('Enter');
    await dialog.waitFor({state: 'hidden'});
    record('prompt answered → dialog closed', Date.now() - t1);
    await waitVerdict(page, 'PASS', serial);
    const s = await getState(ctx.station.port);
    assert.equal(s.verdict.outcome, 'PASS', 'the run went on past the prompt to its end');
    assertCleanConsole(problems);
    await page.close();
    flows.push('prompt answered in the page');
  });

  test('artifacts and assets: no path traversal, CSP on every page', async () => {
    const s = await getState(ctx.station.port);
    const id = s.history[0].run_id;
    const good = await rawRequest(ctx.station.port, `/artifacts/${id}/record.json`);
    assert.equal(good.status, 200);
    const hostile = [
      '/artifacts/../journal.db', `/artifacts/${id}/../../journal.db`, '/artifacts/..%2fjournal.db',
      `/artifacts/${id}/..%2f..%2fjournal.db`, '/artifacts/%2e%2e/%2e%2e/etc/passwd',
      '/artifacts/../../../../etc/passwd', `/artifacts/${id}/%2e%2e%2f%2e%2e%2fetc%2fpasswd`,
      '/static/../../../etc/passwd', '/static/%2e%2e/%2e%2e/CMakeLists.txt',
      '/static/..%2f..%2fCMakeLists.txt', '/artifacts/999999/record.json', '/artifacts/-1/record.json',
      `/artifacts/${id}/record.json%00.html`, `/artifacts/${id}/journal.db`, `/artifacts/${id}/`,
      `/artifacts/${id}x/record.json`, '/artifacts/1e3/record.json', '/..%5c..%5cetc%5cpasswd',
      '//etc/passwd', '/%2e%2e/%2e%2e/etc/passwd',
    ];
    for (const p of hostile) {
      const r = await rawRequest(ctx.station.port, p);
      assert.ok(r.status === 404 || r.status === 400, `${p}: ${r.status}`);
      assert.ok(!r.body.includes('root:') && !r.body.startsWith('SQLite format') &&
                !r.body.includes('cmake_minimum_required'), `${p}: leaked a file`);
    }
    for (const p of ['/', '/static/app.js', '/static/app.css', '/api/state']) {
      const r = await rawRequest(ctx.station.port, p);
      assert.equal(r.status, 200, p);
      const csp = r.headers['content-security-policy'] || '';
      assert.match(csp, /default-src 'none'/, `${p}: CSP`);
      assert.match(csp, /script-src 'self'/, `${p}: CSP`);
      assert.doesNotMatch(csp, /unsafe-inline|unsafe-eval/, `${p}: CSP`);
      assert.equal(r.headers['x-content-type-options'], 'nosniff', p);
    }
    flows.push(`path traversal refused (${hostile.length} paths) + CSP headers`);
  });

  test('the page reconnects when the live connection drops', async () => {
    const page = await ctx.browser.context.newPage();
    let connections = 0;
    let afterReconnect = 0;  // messages the second connection delivered
    await page.routeWebSocket(/\/api\/events/, (ws) => {
      connections += 1;
      const first = connections === 1;
      const server = ws.connectToServer();
      server.onMessage((m) => {
        ws.send(m);
        if (first) ws.close({code: 1011, reason: 'test: connection dropped'});
        else afterReconnect += 1;
      });
    });
    await page.goto(ctx.station.url);
    const link = page.locator('#link');
    await link.filter({hasText: 'reconnecting'}).waitFor();
    const t0 = Date.now();
    const rendersBefore = await page.evaluate(() => window.ypsrigStation.renders);
    await link.filter({hasText: /^live$/}).waitFor();
    record('connection dropped → live again (backoff 250 ms)', Date.now() - t0);
    assert.equal(connections, 2);
    await page.waitForFunction((n) => window.ypsrigStation.renders > n, rendersBefore);
    assert.ok(afterReconnect >= 1, 'the new connection delivered the state');
    await page.close();
    flows.push('reconnect after a dropped connection');
  });

  test('history view after several units', async () => {
    const {page, problems} = await openPage(ctx.browser.context, ctx.station.url);
    const rows = page.locator('#history tbody tr');
    await rows.nth(1).waitFor();
    assert.equal(await rows.count(), (await getState(ctx.station.port)).history.length);
    assert.equal(await page.locator('#history tbody tr .badge').first().textContent(), 'PASS');
    await screenshot(page, 'history');
    assertCleanConsole(problems);
    await page.close();
    flows.push('history of recent units');
  });
});

// A paced sim (--sim-speed 0.25: a pose every ~0.15 s): the run lasts long
// enough for the flows that act while it goes on, and leaves the CPU to the
// browser and the server (at speed 0 the run takes a core and its state,
// thousands of poses, floods every viewer).
describe('station on fixtures/rigs/sim.yaml, mid-run', () => {
  const ctx = useStation({rigFile: rig('sim.yaml'), procedures: [SLOW, QUICK], simSpeed: 0.25});

  test('mid-run: two viewers, reload, second start refused, Stop → terminated, safe state', async () => {
    // A third viewer whose live updates freeze after the first state: it
    // still shows the start view when the run has begun, as a browser
    // would whose update is in flight, and its Start must be refused.
    const stale = await ctx.browser.context.newPage();
    await stale.routeWebSocket(/\/api\/events/, (ws) => {
      const server = ws.connectToServer();
      server.onClose(() => {});  // the page's side stays open
      server.onMessage((m) => {
        ws.send(m);
        server.close();  // no more states reach this page (nor this test's process)
      });
    });
    await stale.goto(ctx.station.url);
    await stale.waitForFunction(() => window.ypsrigStation.renders > 0);

    const first = await openPage(ctx.browser.context, ctx.station.url);
    const page = first.page;
    const serial = 'YPS-000103';
    await scan(page, {serial, procedureName: 'station-slow'});
    await waitState(ctx.station.port, (s) => s.run && s.run.pose && s.run.pose.k >= 3,
                    'three poses of the slow run');
    await page.locator('#run-view').waitFor({state: 'visible'});
    assert.equal(await page.locator('#run-serial').textContent(), serial);
    await page.waitForFunction(() => document.querySelectorAll('#plot circle').length >= 3);
    await screenshot(page, 'running');

    // Second viewer: the same run.
    const second = await openPage(ctx.browser.context, ctx.station.url);
    record('page load mid-run → run shown', second.loadMs);
    await second.page.locator('#run-view').waitFor({state: 'visible'});
    assert.equal(await second.page.locator('#run-serial').textContent(), serial);
    assert.ok(Number(await second.page.locator('#pose-k').textContent()) >= 3);

    // Reload mid-run: the current state, not the start view.
    const t0 = Date.now();
    await page.reload();
    await page.waitForFunction(() => window.ypsrigStation.renders > 0);
    await page.locator('#run-view').waitFor({state: 'visible'});
    record('reload mid-run → run shown', Date.now() - t0);
    assert.equal(await page.locator('#run-serial').textContent(), serial);
    assert.ok(await page.locator('#start-view').isHidden());
    assert.ok((await page.locator('#steps li').count()) > 0);

    // Live updates: both viewers follow the poses.
    const k0 = Number(await second.page.locator('#pose-k').textContent());
    await second.page.waitForFunction((k) => Number(document.getElementById('pose-k').textContent) > k,
                                      k0, {timeout: UI_MS});

    // The stale viewer's start is refused with the server's message.
    assert.ok(await stale.locator('#start-view').isVisible(), 'the stale viewer still offers Start');
    await scan(stale, {serial: 'YPS-000199', procedureName: 'station-quick'});
    const refusal = stale.locator('#serial-error');
    await refusal.filter({hasText: 'in progress'}).waitFor();
    assert.match(await refusal.textContent(), new RegExp(serial));
    const busy = await getState(ctx.station.port);
    assert.equal(busy.run.serial, serial, 'the refused start did not replace the run');
    await stale.close();

    // The second viewer follows the live states (asserted after the Stop);
    // wait for enough of them rather than race the Stop against them.
    await second.page.waitForFunction(() => window.ypsrigStation.drawMs.length > 10, null,
                                      {timeout: UI_MS});

    // Stop, from the keyboard: the focus is on Stop while a run goes on.
    const stop = page.getByRole('button', {name: /^Stop/});
    await stop.focus();
    const t1 = Date.now();
    await page.keyboard.press('Enter');
    await Promise.all([waitVerdict(page, 'ABORTED', serial), waitVerdict(second.page, 'ABORTED', serial)]);
    record('Stop → ABORTED shown (teardown ran)', Date.now() - t1);
    const s = await getState(ctx.station.port);
    assert.equal(s.verdict.outcome, 'ABORTED');
    assert.equal(s.busy, false);


    // Teardown ran (terminate, not abort): its steps are in the record.
    const rec = await page.request.get(new URL(s.history[0].links.json, ctx.station.url).toString());
    const text = await rec.text();
    assert.ok(text.includes('lights-off') && text.includes('park'), 'teardown steps recorded');

    const draw = summarize(await second.page.evaluate(() => window.ypsrigStation.drawMs));
    assert.ok(draw && draw.n > 10, 'the second viewer drew the live states');
    record(`WebSocket message → page drawn, median (n=${draw.n})`, draw.median);
    record('WebSocket message → page drawn, p95', draw.p95);
    record('WebSocket message → page drawn, max', draw.max);
    const latencies = summarize(await page.evaluate(() => window.ypsrigStation.latenciesMs));
    if (latencies) {
      record(`event latency server→page median (n=${latencies.n})`, latencies.median);
      record('event latency server→page p95', latencies.p95);
      record('event latency server→page max', latencies.max);
    }
    assertCleanConsole(first.problems);
    assertCleanConsole(second.problems);
    await second.page.close();
    await page.close();
    flows.push('two viewers + reload mid-run + second start refused + Stop → ABORTED');
  });

  test('Abort asks first: Escape keeps the run, the confirm aborts it', async () => {
    const {page, problems} = await openPage(ctx.browser.context, ctx.station.url);
    const serial = 'YPS-000104';
    await scan(page, {serial, procedureName: 'station-slow'});
    await waitState(ctx.station.port, (s) => s.run && s.run.pose && s.run.pose.k >= 1, 'the first pose');
    await page.getByRole('button', {name: /^Abort/}).click();
    const dialog = page.getByRole('dialog', {name: 'Abort this run?'});
    await dialog.waitFor({state: 'visible'});
    assert.ok(await isFocused(page.locator('#abort-keep')), 'the safe choice has the focus');
    await page.keyboard.press('Escape');
    await dialog.waitFor({state: 'hidden'});
    const k = (await getState(ctx.station.port)).run.pose.k;
    await waitState(ctx.station.port, (s) => s.run && s.run.pose.k > k, 'the run going on', UI_MS);

    await page.getByRole('button', {name: /^Abort/}).click();
    await dialog.waitFor({state: 'visible'});
    const t0 = Date.now();
    await dialog.getByRole('button', {name: 'Abort run'}).click();
    await waitVerdict(page, 'ABORTED', serial);
    record('Abort confirmed → ABORTED shown', Date.now() - t0);
    assertCleanConsole(problems);
    await page.close();
    flows.push('Abort with confirmation');
  });
});

// Stop pressed in the page while the stage travels, and the safe state read
// at the hardware side: the stage and LEDs are Modbus devices of `ypsrig sim
// serve` (tests/station_server/test_station_hardware.cpp does the same over HTTP).
describe('station on a Modbus rig (ypsrig sim serve): Stop at the hardware side', () => {
  const tmp = mkdtempSync(path.join(os.tmpdir(), 'ypsrig-station-modbus-'));
  const hw = {sim: null};
  const options = {procedures: [procedure('stop.yaml')]};
  before(async () => {
    hw.sim = await startModbusSim(rig('sim.yaml'), tmp);
    options.rigFile = writeModbusRig(tmp, hw.sim.port);
  });
  const ctx = useStation(options);
  after(async () => {
    if (hw.sim) await hw.sim.stop();
    rmSync(tmp, {recursive: true, force: true});
  });

  test('Stop in the page mid-move: LEDs off and the stage stopped, read over Modbus', async () => {
    const {page, problems} = await openPage(ctx.browser.context, ctx.station.url);
    for (const d of (await getState(ctx.station.port)).devices) assert.equal(d.state, 'up', d.name);
    const serial = 'YPS-000501';
    await scan(page, {serial});
    // The long move: the drive got its second x move (home and pose 1 came first).
    const until = Date.now() + RUN_END_MS;
    while (hw.sim.count('move', 0) < 2 && Date.now() < until) await new Promise((r) => setTimeout(r, 5));
    assert.ok(hw.sim.count('move', 0) >= 2, `the long move began\n${ctx.station.output()}`);
    await page.waitForTimeout(300);  // well inside the 2.8 s move
    const stopsBefore = hw.sim.count('stop', 0);
    const stop = page.getByRole('button', {name: /^Stop/});
    await stop.focus();
    const t0 = Date.now();
    await page.keyboard.press('Enter');
    await waitVerdict(page, 'ABORTED', serial);
    record('Stop mid-move → ABORTED shown (Modbus rig)', Date.now() - t0);
    const s = await getState(ctx.station.port);
    assert.equal(s.run.steps.at(-1).name, 'lights-out');
    assert.equal(s.run.steps.at(-1).state, 'pass', 'teardown ran');

    // The hardware side, as any Modbus peer reads it.
    assert.ok(hw.sim.count('stop', 0) > stopsBefore, 'a stop command reached the drive');
    const coils = await modbusRead(hw.sim.port, 1, 0, 25);
    assert.deepEqual([...coils], [0, 0, 0, 0], 'all 25 LED coils read 0');
    // The drive ramps down after the stop command (sim map: 200 mm/s at
    // 2000 mm/s², 0.1 s): it must read not busy within STANDSTILL_BOUND_MS.
    const STANDSTILL_BOUND_MS = 1000;  // 10x the ramp-down, for a loaded machine
    const tRead = Date.now();
    let status = 1;
    while ((status & 1) && Date.now() - tRead < STANDSTILL_BOUND_MS) {
      status = (await modbusRead(hw.sim.port, 4, 2, 1)).readUInt16BE(0);
      if (status & 1) await new Promise((r) => setTimeout(r, 10));
    }
    assert.equal(status & 1, 0, `axis x not busy within ${STANDSTILL_BOUND_MS} ms (status ${status})`);
    assertCleanConsole(problems);
    await page.close();
    flows.push('Stop mid-move in the page → LEDs off, stage stopped (Modbus, sim serve)');
  });
});

describe('station on fixtures/rigs/sim-tilt.yaml', () => {
  const ctx = useStation({rigFile: rig('sim-tilt.yaml'), procedures: [UNCALIBRATED]});

  test('a failing unit → FAIL with its measurement named', async () => {
    const {page, problems} = await openPage(ctx.browser.context, ctx.station.url);
    assert.ok(await page.locator('#procedure-field').isHidden(), 'one procedure: no choice shown');
    const serial = 'YPS-000201';
    const t0 = Date.now();
    await scan(page, {serial});
    await waitVerdict(page, 'FAIL', serial);
    record('scan → FAIL shown (sim-tilt)', Date.now() - t0);
    const s = await getState(ctx.station.port);
    assert.equal(s.verdict.outcome, 'FAIL');
    assert.ok(s.verdict.failing.length > 0, 'the server names the failing measurements');
    const shown = await page.locator('#verdict-failing').textContent();
    assert.ok(s.verdict.failing.some((f) => f.measurement === 'position_error_mm'),
              JSON.stringify(s.verdict.failing));
    for (const f of s.verdict.failing) assert.ok(shown.includes(f.measurement), `${f.measurement} shown`);
    await screenshot(page, 'fail');
    // Kept until the next unit starts: a reload still shows it.
    await page.reload();
    await waitVerdict(page, 'FAIL', serial);
    assertCleanConsole(problems);
    await page.close();
    flows.push('failing unit → FAIL with the measurement named');
  });
});

describe('station security: token', () => {
  const TOKEN = 'test-token-4f1c9a';  // any text: the server compares it, the test supplies it
  const tmp = mkdtempSync(path.join(os.tmpdir(), 'ypsrig-station-token-'));
  const ctx = useStation({rigFile: rig('sim.yaml'), procedures: [QUICK],
                          tokenFile: writeToken(tmp, TOKEN)});
  after(() => rmSync(tmp, {recursive: true, force: true}));

  test('off loopback the server refuses to start without a token', async () => {
    const port = await freePort();
    const dir = mkdtempSync(path.join(os.tmpdir(), 'ypsrig-station-refuse-'));
    try {
      const r = await expectRefusal(['station', 'serve', '--rig', rig('sim.yaml'), '--procedure', QUICK,
                                     '--out', path.join(dir, 'out'), '--db', path.join(dir, 'j.db'),
                                     '--listen', `0.0.0.0:${port}`], 20000);
      assert.notEqual(r.code, null, 'exits instead of serving');
      assert.equal(r.code, 2, r.output());
      assert.match(r.output(), /token/i);
    } finally {
      rmSync(dir, {recursive: true, force: true});
    }
    flows.push('token required off loopback (refused to start)');
  });

  test('a configured token is asked in the page, kept for the tab, sent as Bearer', async () => {
    const {page, problems} = await openPage(ctx.browser.context, ctx.station.url);
    const s = await getState(ctx.station.port);
    assert.equal(s.auth_required, true);
    const tokenView = page.locator('#token-view');
    await tokenView.waitFor({state: 'visible'});
    assert.ok(await isFocused(page.locator('#token')));

    // Without the right token the server refuses and the page asks again.
    await page.keyboard.type('wrong-token');
    await page.keyboard.press('Enter');
    await tokenView.waitFor({state: 'hidden'});
    await scan(page, {serial: 'YPS-000301'});
    await tokenView.waitFor({state: 'visible'});
    assert.equal((await getState(ctx.station.port)).busy, false, 'a refused token starts nothing');
    assert.equal(await page.evaluate(() => sessionStorage.getItem('ypsrig.token')), null);

    await page.locator('#token').fill(TOKEN);
    await page.locator('#token').press('Enter');
    await tokenView.waitFor({state: 'hidden'});
    assert.equal(await page.evaluate(() => sessionStorage.getItem('ypsrig.token')), TOKEN);
    await scan(page, {serial: 'YPS-000301'});
    await waitVerdict(page, 'PASS', 'YPS-000301');

    // API level: no token 401, a wrong one 401, never a run.
    for (const auth of [null, 'Bearer nope']) {
      const headers = {'Content-Type': 'application/json', 'X-Ypsrig-Csrf': s.csrf,
                       Origin: ctx.station.url.replace(/\/$/, '')};
      if (auth) headers.Authorization = auth;
      const r = await rawRequest(ctx.station.port, '/api/start', {
        method: 'POST', headers,
        body: JSON.stringify({serial: 'YPS-000302', operator: 'ana', procedure: 'station-quick'})});
      assert.equal(r.status, 401, `start with ${auth}`);
    }
    assert.equal((await getState(ctx.station.port)).busy, false);
    assertCleanConsole(problems);
    await page.close();
    flows.push('token entry in the page (wrong one refused, right one used)');
  });
});

after(() => {
  console.log(`ypsrig: ${YPSRIG}\nflows: \n  ${flows.join('\n  ')}`);
  printTimings();
});
