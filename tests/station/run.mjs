// ctest's entry point for the station's browser tests: checks what they
// need (said plainly when missing: scripts/setup installs all of it), then
// runs station.test.mjs with node's test runner, one file, its exit code.
// Not a skip: a missing piece fails the test, CI must have them all.
import {spawnSync} from 'node:child_process';
import {existsSync} from 'node:fs';
import path from 'node:path';
import {fileURLToPath} from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const chromium = process.env.CHROMIUM || '/usr/bin/chromium';
const ypsrig = process.env.YPSRIG || '';
const missing = [];
if (!existsSync(path.join(here, 'node_modules/playwright-core/package.json'))) {
  missing.push(`playwright-core is not installed in ${here}/node_modules: run scripts/setup ` +
               `(it runs 'npm ci' there)`);
}
if (!existsSync(chromium)) missing.push(`no Chromium at ${chromium}: run scripts/setup (Debian's chromium)`);
if (!ypsrig || !existsSync(ypsrig)) missing.push(`no ypsrig binary at '${ypsrig}' (YPSRIG)`);
if (missing.length > 0) {
  console.error(`station browser tests cannot run:\n  ${missing.join('\n  ')}`);
  process.exit(1);
}
const r = spawnSync(process.execPath, ['--test', path.join(here, 'station.test.mjs')],
                    {stdio: 'inherit', cwd: here});
process.exit(r.status === null ? 1 : r.status);
