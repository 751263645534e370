// Drives the installed headless Chromium against a running dashboard (tests/dashboard.rs starts
// the simulation and this script, then checks the figures it prints as one JSON line).
//
//   node dashboard.mjs URL OUT_DIR FLOTILLA HOST ACTOR
//
// It loads the page, collects console errors, compares every boat the map draws with the truth in
// /api/snapshot, runs `flotilla kill --host HOST ACTOR` and times how long the page takes to show
// the higher restart count, filters the log tail to HOST, and saves a screenshot in OUT_DIR.
import { execFileSync } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";

const [url, outDir, flotilla, host, actor] = process.argv.slice(2);
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";
// The whole script ends by itself: the test waits for it, never the other way round.
setTimeout(() => { console.error("browser test timed out"); process.exit(3); }, 90_000).unref();

const result = { console_errors: [], boats_checked: 0, max_truth_offset_m: null, max_render_offset_m: null };
const userDataDir = mkdtempSync(join(tmpdir(), "flotilla-chromium-"));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: CHROMIUM,
  headless: true,
  args: ["--headless", "--no-sandbox", "--disable-gpu"],
  viewport: { width: 1400, height: 1000 },
});
try {
  const page = context.pages()[0] || await context.newPage();
  page.on("console", (m) => { if (m.type() === "error") result.console_errors.push(m.text()); });
  page.on("pageerror", (e) => result.console_errors.push(String(e)));
  await page.goto(url, { waitUntil: "load", timeout: 20_000 });
  await page.waitForFunction(() => document.querySelectorAll("circle.boat-truth").length > 0, null, { timeout: 30_000 });

  // The map: where each true boat is drawn, read back from the rendered geometry, against the
  // truth the API serves at (nearly) the same moment.
  const drawn = await page.evaluate(() => {
    const svg = document.getElementById("map");
    const toWorld = svg.getScreenCTM().inverse();
    return [...document.querySelectorAll("circle.boat-truth")].map((c) => {
      const box = c.getBoundingClientRect();
      const p = new DOMPoint(box.x + box.width / 2, box.y + box.height / 2).matrixTransform(toWorld);
      return { id: Number(c.dataset.boat), x: Number(c.dataset.x), y: Number(c.dataset.y), rx: p.x, ry: -p.y };
    });
  });
  const snapshot = await (await fetch(new URL("/api/snapshot", url))).json();
  let truthOffset = 0, renderOffset = 0;
  for (const d of drawn) {
    const boat = snapshot.boats.find((b) => b.id === d.id && b.truth);
    if (!boat) continue;
    truthOffset = Math.max(truthOffset, Math.hypot(boat.truth.x - d.rx, boat.truth.y - d.ry));
    renderOffset = Math.max(renderOffset, Math.hypot(d.x - d.rx, d.y - d.ry));
    result.boats_checked += 1;
  }
  result.max_truth_offset_m = truthOffset;
  result.max_render_offset_m = renderOffset;
  result.truth_boats = snapshot.boats.filter((b) => b.truth).length;

  // A kill: the restart count on the page, before and after.
  const row = `tr[data-host="${host}"][data-actor="${actor}"] td.restarts`;
  await page.waitForSelector(row, { timeout: 20_000 });
  const restarts = async () => Number(await page.textContent(row));
  result.restarts_before = await restarts();
  // The clock starts when the kill is done: the CLI's own start-up on a loaded machine is not
  // the dashboard's delay (it is reported apart).
  const asked = Date.now();
  execFileSync(flotilla, ["kill", "--host", host, actor], { stdio: ["ignore", "ignore", "inherit"] });
  const killed = Date.now();
  result.kill_command_ms = killed - asked;
  let after = result.restarts_before;
  while (after <= result.restarts_before && Date.now() - killed < 10_000) {
    await page.waitForTimeout(25);
    after = await restarts();
  }
  result.restarts_after = after;
  result.restart_shown_ms = Date.now() - killed;
  result.updates = Number(await page.evaluate(() => document.body.dataset.updates));

  // The log tail's filters: one host's records only, on the page and from /api/logs.
  await page.selectOption("#log-host", host);
  await page.waitForTimeout(300);
  const lines = await page.evaluate(() => [...document.querySelectorAll("#logs div")].map((d) => d.dataset.host));
  const api = await (await fetch(new URL(`/api/logs?host=${encodeURIComponent(host)}&level=INFO`, url))).json();
  result.log_filter = {
    page_shown: lines.length,
    page_all_match: lines.every((h) => h === host),
    api_count: api.length,
    api_all_match: api.every((r) => r.host === host && ["INFO", "WARN", "ERROR"].includes(r.level)),
  };

  result.screenshot = join(outDir, "dashboard.png");
  await page.screenshot({ path: result.screenshot, fullPage: true });
} catch (e) {
  result.error = String(e && e.stack || e);
} finally {
  await context.close();
  rmSync(userDataDir, { recursive: true, force: true });
}
console.log(JSON.stringify(result));
