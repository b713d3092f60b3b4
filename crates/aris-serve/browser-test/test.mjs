// Browser test of `aris serve` (scripts/browser-test.sh starts the server): Debian's chromium
// driven by playwright-core. Checks that moving the pendulum-mass slider shows the antiresonance
// `aris tune --json` computes for that value (the CLI run on a temporary copy of the file with the
// value edited in), that the plot redrew, that an invalid value shows the CLI's error text, and
// that no console errors occurred; saves a screenshot.
import { chromium } from "playwright-core";
import { execFileSync, spawnSync } from "node:child_process";
import { mkdtempSync, readFileSync, writeFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import assert from "node:assert/strict";

const [url, aris, modelFile, screenshot] = process.argv.slice(2);
const source = readFileSync(modelFile, "utf8");
const tmp = mkdtempSync(join(tmpdir(), "aris-serve-test-"));
const PATH = "isolator.m_d";

// The model file with m_d set, as a person would edit it.
function edited(value) {
  const re = /^(m_d\s*=\s*)([^\s#]+)/m;
  assert.ok(re.test(source), "the example writes m_d");
  const f = join(tmp, "edited.toml");
  writeFileSync(f, source.replace(re, `$1${value}`));
  return f;
}
function cliTune(value) {
  const out = execFileSync(aris, ["tune", "--json", edited(value)], { encoding: "utf8" });
  return JSON.parse(out).isolators[0].antiresonance_hz.model;
}
function cliError(value) {
  const r = spawnSync(aris, ["tune", edited(value)], { encoding: "utf8" });
  assert.equal(r.status, 2, "aris tune refuses the value with exit 2");
  // "error: FILE:LINE:COL: message" -> ":LINE:COL: message" (the file names differ).
  const first = r.stderr.split("\n")[0].replace(/^error: /, "");
  return first.slice(first.indexOf(".toml:") + 5);
}

const consoleErrors = [];
const expectedErrors = []; // the browser's own log line for a refused (4xx) request
let allowed = [];          // console errors a refused request is expected to log
const browser = await chromium.launch({ executablePath: "/usr/bin/chromium", args: ["--no-sandbox"] });
let failed = 0, passed = 0;
async function check(name, f) {
  try { await f(); passed++; console.log(`ok - ${name}`); }
  catch (e) { failed++; console.log(`FAIL - ${name}\n${e.stack || e}`); }
}
try {
  const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
  page.on("console", (m) => {
    if (m.type() !== "error") return;
    const t = m.text();
    if (allowed.some((re) => re.test(t))) expectedErrors.push(t); else consoleErrors.push(t);
  });
  page.on("pageerror", (e) => consoleErrors.push("page error: " + e.message));
  await page.goto(url);
  const ar = page.locator("#antiresonance");
  await page.waitForFunction(() => Number(document.body.dataset.redraws) >= 1, null, { timeout: 20000 });
  const slider = page.locator(`[id="slider-${PATH}"]`);
  const field = page.locator(`[id="num-${PATH}"]`);
  const settle = async () => {
    // Settled: the last evaluation drawn is for the value in the field, and nothing is in flight.
    await page.waitForFunction((p) => {
      const s = window.arisStudio; const f = document.getElementById("num-" + p);
      return s && s.idle() && s.last() && s.last().values[p] === Number(f.value);
    }, PATH, { timeout: 20000 });
  };

  await check("the file's antiresonance equals aris tune --json", async () => {
    await settle();
    const shown = Number(await ar.getAttribute("data-value"));
    const want = cliTune(await field.inputValue());
    assert.ok(Math.abs(shown / want - 1) < 1e-12, `page ${shown}, aris tune ${want}`);
  });

  const before = await page.locator("#amp canvas").screenshot();
  const redrawsBefore = Number(await page.evaluate(() => document.body.dataset.redraws));
  await check("moving the pendulum-mass slider shows aris tune's antiresonance for that value", async () => {
    const box = await slider.boundingBox();
    const y = box.y + box.height / 2;
    await page.mouse.move(box.x + box.width * 0.5, y);
    await page.mouse.down();
    // To about 1.43 kg: the notch moves from 27.1 Hz onto 4Ω of the 383 rpm rotor (25.5 Hz).
    for (let i = 1; i <= 10; i++) await page.mouse.move(box.x + box.width * (0.5 + 0.0027 * i), y);
    await page.mouse.up();
    await settle();
    const value = await field.inputValue();
    assert.notEqual(Number(value), 1.27, "the slider moved the value");
    const shown = Number(await ar.getAttribute("data-value"));
    const want = cliTune(value);
    assert.ok(Math.abs(shown / want - 1) < 1e-12, `m_d = ${value}: page ${shown}, aris tune ${want}`);
    assert.equal((await ar.textContent()).trim(), `${want.toFixed(4)} Hz`);
    console.log(`   m_d = ${value} kg: antiresonance ${shown} Hz (aris tune: ${want} Hz)`);
  });

  await check("the plot redrew", async () => {
    const redraws = Number(await page.evaluate(() => document.body.dataset.redraws));
    assert.ok(redraws > redrawsBefore, `redraws ${redrawsBefore} -> ${redraws}`);
    const after = await page.locator("#amp canvas").screenshot();
    assert.ok(!before.equals(after), "the amplitude canvas changed");
  });

  const good = await field.inputValue();
  await check("an invalid value shows the CLI's error, then clears", async () => {
    allowed = [/status of 422/];
    await field.fill("-1");
    await field.press("Enter");
    await page.locator("#error").waitFor({ state: "visible", timeout: 20000 });
    const text = await page.locator("#error-text").textContent();
    const first = text.split("\n")[0];
    const want = cliError("-1");
    assert.ok(first.endsWith(want), `page: ${first}\ncli: ${want}`);
    assert.equal(await page.evaluate(() => document.body.dataset.lastStatus), "422");
    allowed = [/status of 4(00|22)/];
    await field.fill("abc");
    await field.press("Enter");
    await page.waitForFunction(() => document.getElementById("error-text").textContent.includes("is not a number"), null, { timeout: 20000 });
    await field.fill(good);
    await field.press("Enter");
    await page.locator("#error").waitFor({ state: "hidden", timeout: 20000 });
    await settle();
    allowed = [];
  });

  await check("server time per 2000-point evaluation is reported", async () => {
    const t = await page.evaluate(() => window.arisStudio.last().timing);
    console.log(`   server: total ${t.total_ms.toFixed(1)} ms, sweep ${t.frf_ms.toFixed(1)} ms, tuning ${t.tuning_ms.toFixed(1)} ms, time history ${t.time_ms.toFixed(1)} ms`);
    assert.ok(t.total_ms > 0);
  });

  await page.screenshot({ path: screenshot, fullPage: true });
  console.log(`   screenshot: ${screenshot}`);

  await check("no console errors", async () => {
    assert.deepEqual(consoleErrors, []);
    console.log(`   (${expectedErrors.length} expected log line(s) of the refused requests: ${[...new Set(expectedErrors)].join("; ")})`);
  });
} finally {
  await browser.close();
  rmSync(tmp, { recursive: true, force: true });
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
