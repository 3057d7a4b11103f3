#!/usr/bin/env node
// Opens every HTML report in headless Chromium (Debian's /usr/bin/chromium, driven by
// playwright-core; no browser download) and fails when a page does not load cleanly:
//
//   - a console message of level error, or an uncaught exception in the page;
//   - a request that failed, or any request at all besides the page itself (a report is
//     self-contained: every image and CSS url() is a data: URI, nothing is fetched);
//   - an <img> that is not complete with naturalWidth > 0 (a missing or corrupt image);
//   - a resource reference (img src/srcset, script src, link href, CSS url(), ...) that is
//     not a data: URI, even if it happened to load.
//
// A full-page screenshot of every page is kept under --screenshots (default
// target/report-screenshots/<name>.png, the name taken from the path under target/).
//
// Usage:
//   node scripts/check-reports.mjs [--self-test REPORT.html] [--screenshots DIR] PATH...
//
// PATH is an HTML file, a directory (every *.html below it, recursively) or a glob
// (`*`, `?` and `**`, for when the shell does not expand it). A path that matches no HTML
// file is an error, so a report that stopped being written is noticed.
//
// --self-test REPORT.html first writes deliberately broken copies of that report under
// target/report-check-selftest/ (a missing image file, a relative image that does load, a
// corrupt data: image, a thrown JS error, a console.error, an external image, a CSS url()
// to a file) and checks that each is refused for its own reason and that the intact copy
// passes; the self-test failing is reported like any other failure.
//
// The playwright-core package comes from scripts/report-check/package-lock.json, installed
// by .ci/run into target/report-check (or the directory in XRUDDER_REPORT_CHECK_ENV).
// Exit status: 0 all pages clean, 1 some page (or the self-test) failed, 2 bad usage.

import { createRequire } from "node:module";
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath, pathToFileURL } from "node:url";

const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..");
const CHROMIUM = process.env.XRUDDER_CHROMIUM || "/usr/bin/chromium";
const ENV_DIR = process.env.XRUDDER_REPORT_CHECK_ENV || path.join(ROOT, "target", "report-check");
const PAGE_TIMEOUT_MS = 60_000;
const IMAGE_WAIT_MS = 10_000;
// The whole check is bounded, so that a browser that stops answering fails CI instead of
// holding it.
const WATCHDOG_MS = 20 * 60_000;
// Flags that work as root on a closed network (without the background-networking ones
// Chromium keeps trying connections that the network refuses).
const CHROMIUM_ARGS = [
  "--no-sandbox",
  "--disable-gpu",
  "--disable-quic",
  "--no-first-run",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
];

function usage(message) {
  process.stderr.write(
    `check-reports: ${message}\n` +
      "usage: node scripts/check-reports.mjs [--self-test REPORT.html] [--screenshots DIR] PATH...\n",
  );
  process.exit(2);
}

function parseArgs(argv) {
  const opts = { selfTest: null, screenshots: path.join(ROOT, "target", "report-screenshots"), paths: [] };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    if (a === "--self-test" || a === "--screenshots") {
      const v = argv[++i];
      if (v === undefined) usage(`${a} needs a value`);
      if (a === "--self-test") opts.selfTest = v;
      else opts.screenshots = path.resolve(v);
    } else if (a === "-h" || a === "--help") {
      process.stdout.write(fs.readFileSync(fileURLToPath(import.meta.url), "utf8").split("\n\nimport")[0] + "\n");
      process.exit(0);
    } else if (a.startsWith("-")) {
      usage(`unknown option ${a}`);
    } else {
      opts.paths.push(a);
    }
  }
  if (opts.paths.length === 0 && !opts.selfTest) usage("no report path given");
  return opts;
}

// ---------------------------------------------------------------- finding the pages

function htmlBelow(dir) {
  const found = [];
  for (const entry of fs.readdirSync(dir, { withFileTypes: true })) {
    const p = path.join(dir, entry.name);
    if (entry.isDirectory()) found.push(...htmlBelow(p));
    else if (entry.isFile() && entry.name.endsWith(".html")) found.push(p);
  }
  return found;
}

function globToRegExp(pattern) {
  let re = "";
  for (let i = 0; i < pattern.length; i++) {
    const c = pattern[i];
    if (c === "*" && pattern[i + 1] === "*") {
      i++;
      if (pattern[i + 1] === "/") {
        re += "(?:.*/)?";
        i++;
      } else re += ".*";
    } else if (c === "*") re += "[^/]*";
    else if (c === "?") re += "[^/]";
    else re += c.replace(/[.+^${}()|[\]\\]/g, "\\$&");
  }
  return new RegExp(`^${re}$`);
}

function expand(arg) {
  if (!/[*?]/.test(arg)) {
    let st;
    try {
      st = fs.statSync(arg);
    } catch {
      return { error: `${arg}: does not exist` };
    }
    const files = st.isDirectory() ? htmlBelow(arg) : [arg];
    return files.length ? { files } : { error: `${arg}: no .html file below this directory` };
  }
  const parts = arg.split("/");
  const fixed = [];
  while (parts.length && !/[*?]/.test(parts[0])) fixed.push(parts.shift());
  const base = fixed.length ? fixed.join("/") || "/" : ".";
  const re = globToRegExp(parts.join("/"));
  const files = [];
  const walk = (dir, rel) => {
    let entries;
    try {
      entries = fs.readdirSync(dir, { withFileTypes: true });
    } catch {
      return;
    }
    for (const e of entries) {
      const r = rel ? `${rel}/${e.name}` : e.name;
      const p = path.join(dir, e.name);
      if (e.isDirectory()) walk(p, r);
      else if (e.isFile() && re.test(r)) files.push(p);
    }
  };
  walk(base, "");
  const html = files.filter((f) => f.endsWith(".html"));
  return html.length ? { files: html } : { error: `${arg}: the pattern matches no .html file` };
}

// target/ci-reports/paper-heading/report.html -> ci-reports-paper-heading
function screenshotName(file, taken) {
  let rel = path.relative(path.join(ROOT, "target"), path.resolve(file));
  if (rel.startsWith("..")) rel = path.relative(ROOT, path.resolve(file));
  rel = rel.replace(/\\/g, "/").replace(/\/report\.html$/, "").replace(/\.html$/, "");
  let name = rel.replace(/[^A-Za-z0-9._-]+/g, "-").replace(/^-+|-+$/g, "") || "report";
  let n = name;
  for (let k = 2; taken.has(n); k++) n = `${name}-${k}`;
  taken.add(n);
  return n;
}

// ---------------------------------------------------------------- checking one page

const short = (s, n = 120) => (s.length > n ? `${s.slice(0, n)}...` : s);

// Runs in the page: every image's state and every resource reference that is not data:.
function inspectPage() {
  const images = [...document.images].map((img) => ({
    src: img.getAttribute("src") || "",
    complete: img.complete,
    naturalWidth: img.naturalWidth,
    alt: img.getAttribute("alt") || "",
  }));
  const refs = [];
  const isData = (u) => /^\s*data:/i.test(u);
  const attrs = [
    ["img", "src"],
    ["img", "srcset"],
    ["source", "src"],
    ["source", "srcset"],
    ["script", "src"],
    ["link", "href"],
    ["iframe", "src"],
    ["frame", "src"],
    ["embed", "src"],
    ["object", "data"],
    ["video", "src"],
    ["video", "poster"],
    ["audio", "src"],
    ["track", "src"],
    ["input", "src"],
    ["image", "href"],
    ["image", "xlink:href"],
    ["use", "href"],
    ["use", "xlink:href"],
    ["feImage", "href"],
  ];
  for (const [tag, attr] of attrs) {
    for (const el of document.getElementsByTagName(tag)) {
      const v = el.getAttribute(attr);
      if (v === null) continue;
      // <use href="#id"> points inside the page.
      if (tag === "use" && v.startsWith("#")) continue;
      const urls = attr === "srcset" ? v.split(",").map((s) => s.trim().split(/\s+/)[0]) : [v];
      for (const u of urls) if (!isData(u)) refs.push(`<${tag} ${attr}="${u}">`);
    }
  }
  const cssUrls = (text, where) => {
    for (const m of text.matchAll(/url\(\s*(['"]?)(.*?)\1\s*\)/g)) {
      if (!isData(m[2]) && !m[2].startsWith("#")) refs.push(`${where} url(${m[2]})`);
    }
    for (const m of text.matchAll(/@import\s+(['"])(.*?)\1/g)) refs.push(`${where} @import ${m[2]}`);
  };
  for (const sheet of document.styleSheets) {
    let rules = [];
    try {
      rules = [...sheet.cssRules];
    } catch {
      refs.push(`stylesheet ${sheet.href} (unreadable)`);
    }
    for (const r of rules) cssUrls(r.cssText, "CSS");
  }
  for (const el of document.querySelectorAll("[style]")) cssUrls(el.getAttribute("style"), `<${el.localName} style>`);
  return { images, refs, title: document.title, height: document.documentElement.scrollHeight };
}

async function checkPage(context, file, screenshotPath) {
  const url = pathToFileURL(path.resolve(file)).href;
  const problems = [];
  const page = await context.newPage();
  page.on("console", (msg) => {
    if (msg.type() === "error" || msg.type() === "assert") problems.push(`console ${msg.type()}: ${short(msg.text())}`);
  });
  page.on("pageerror", (err) => problems.push(`uncaught exception: ${short(String(err.message || err))}`));
  page.on("request", (req) => {
    const u = req.url();
    if (u !== url && !u.startsWith("data:")) problems.push(`request besides the page: ${short(u)}`);
  });
  page.on("requestfailed", (req) => {
    problems.push(`failed request: ${short(req.url())} (${req.failure()?.errorText ?? "?"})`);
  });
  page.on("response", (res) => {
    if (res.status() >= 400) problems.push(`HTTP ${res.status()}: ${short(res.url())}`);
  });
  let info = null;
  try {
    await page.goto(url, { waitUntil: "load", timeout: PAGE_TIMEOUT_MS });
    // An image still decoding after the load event gets a few seconds more.
    await page.evaluate(
      (ms) =>
        Promise.race([
          Promise.all([...document.images].filter((i) => !i.complete).map((i) => new Promise((r) => (i.onload = i.onerror = r)))),
          new Promise((r) => setTimeout(r, ms)),
        ]),
      IMAGE_WAIT_MS,
    );
    info = await page.evaluate(inspectPage);
    for (const img of info.images) {
      if (!(img.complete && img.naturalWidth > 0)) {
        problems.push(`image not shown (complete=${img.complete}, naturalWidth=${img.naturalWidth}): alt="${img.alt}" src="${short(img.src, 60)}"`);
      }
    }
    for (const r of info.refs) problems.push(`not embedded as a data: URI: ${short(r)}`);
    fs.mkdirSync(path.dirname(screenshotPath), { recursive: true });
    await page.screenshot({ path: screenshotPath, fullPage: true, timeout: PAGE_TIMEOUT_MS });
  } catch (err) {
    problems.push(`page did not load or could not be inspected: ${short(String(err.message || err), 300)}`);
  } finally {
    await page.close();
  }
  return { problems: [...new Set(problems)], info };
}

// ---------------------------------------------------------------- the self-test

// Broken copies of a real report, each with the problem that must be found in it.
function writeSelfTestPages(reportFile, dir) {
  const html = fs.readFileSync(reportFile, "utf8");
  const img = /<img\b[^>]*?\bsrc="(data:image\/png;base64,([^"]*))"/.exec(html);
  if (!img) throw new Error(`${reportFile}: has no data: PNG image to break`);
  const [, dataUri, b64] = img;
  const withSrc = (src) => html.replace(dataUri, src);
  const inject = (snippet) => html.replace(/<\/body>/i, `${snippet}</body>`);
  fs.rmSync(dir, { recursive: true, force: true });
  fs.mkdirSync(dir, { recursive: true });
  fs.writeFileSync(path.join(dir, "figure.png"), Buffer.from(b64, "base64"));
  const cases = [
    { name: "intact", html, expect: null },
    { name: "missing-image", html: withSrc("no-such-figure.png"), expect: /image not shown/ },
    { name: "relative-image", html: withSrc("figure.png"), expect: /not embedded as a data: URI: <img src="figure\.png">/ },
    { name: "corrupt-data-image", html: withSrc(`data:image/png;base64,${b64.slice(0, 40)}`), expect: /image not shown/ },
    { name: "js-error", html: inject("<script>undefinedFunction();</script>"), expect: /uncaught exception/ },
    { name: "console-error", html: inject("<script>console.error('broken');</script>"), expect: /console error: broken/ },
    { name: "external-image", html: withSrc("http://127.0.0.1:9/figure.png"), expect: /request besides the page: http:\/\/127\.0\.0\.1:9/ },
    { name: "css-url", html: html.replace(/<\/style>/i, "body{background:url(figure.png)}</style>"), expect: /not embedded as a data: URI: CSS url\(figure\.png\)/ },
  ];
  for (const c of cases) {
    c.file = path.join(dir, `${c.name}.html`);
    fs.writeFileSync(c.file, c.html);
  }
  return cases;
}

// ---------------------------------------------------------------- main

async function main() {
  const opts = parseArgs(process.argv.slice(2));
  setTimeout(() => {
    process.stderr.write(`check-reports: gave up after ${WATCHDOG_MS / 60_000} min\n`);
    process.exit(1);
  }, WATCHDOG_MS).unref();
  const failures = [];
  const pages = [];
  for (const arg of opts.paths) {
    const r = expand(arg);
    if (r.error) failures.push(r.error);
    else pages.push(...r.files.sort());
  }
  // A page named by two arguments is checked once.
  const seen = new Set();
  pages.splice(0, pages.length, ...pages.filter((f) => !seen.has(path.resolve(f)) && seen.add(path.resolve(f))));
  if (!fs.existsSync(CHROMIUM)) {
    process.stderr.write(`check-reports: ${CHROMIUM} is missing (Debian: apt-get install chromium)\n`);
    process.exit(1);
  }
  let chromium;
  try {
    ({ chromium } = createRequire(path.join(ENV_DIR, "package.json"))("playwright-core"));
  } catch (err) {
    process.stderr.write(
      `check-reports: playwright-core is not installed in ${ENV_DIR}: ` +
        "cp scripts/report-check/package*.json target/report-check/ && (cd target/report-check && npm ci)\n",
    );
    process.exit(1);
  }
  const t0 = Date.now();
  const browser = await chromium.launch({ executablePath: CHROMIUM, headless: true, args: CHROMIUM_ARGS });
  // No network in a report: every request is refused by the check, and the browser
  // is offline so that nothing leaves the machine even if a page asks.
  const context = await browser.newContext({ viewport: { width: 1200, height: 900 }, offline: true });
  const taken = new Set();
  try {
    if (opts.selfTest) {
      const dir = path.join(ROOT, "target", "report-check-selftest");
      let cases = [];
      try {
        cases = writeSelfTestPages(opts.selfTest, dir);
      } catch (err) {
        failures.push(`self-test: ${err.message}`);
      }
      for (const c of cases) {
        const { problems } = await checkPage(context, c.file, path.join(dir, `${c.name}.png`));
        if (c.expect === null) {
          if (problems.length) failures.push(`self-test: the intact copy ${c.file} was refused: ${problems.join("; ")}`);
          else console.log(`self-test ok   ${c.name}: passes`);
        } else if (!problems.some((p) => c.expect.test(p))) {
          failures.push(
            `self-test: ${c.file} was not refused for ${c.expect} (found: ${problems.length ? problems.join("; ") : "nothing"})`,
          );
        } else {
          console.log(`self-test ok   ${c.name}: refused: ${problems.join("; ")}`);
        }
      }
    }
    for (const file of pages) {
      const shot = path.join(opts.screenshots, `${screenshotName(file, taken)}.png`);
      const { problems, info } = await checkPage(context, file, shot);
      if (problems.length) {
        for (const p of problems) failures.push(`${file}: ${p}`);
        console.log(`FAIL  ${file}`);
      } else {
        console.log(`ok    ${file}: ${info.images.length} images, ${info.height} px tall -> ${path.relative(ROOT, shot)}`);
      }
    }
  } finally {
    await browser.close();
  }
  const secs = ((Date.now() - t0) / 1000).toFixed(1);
  if (failures.length) {
    process.stderr.write(`\ncheck-reports: ${failures.length} problem(s) in ${pages.length} page(s), ${secs} s:\n`);
    for (const f of failures) process.stderr.write(`  - ${f}\n`);
    process.exit(1);
  }
  console.log(`check-reports: ${pages.length} page(s) clean in ${secs} s`);
}

main().catch((err) => {
  process.stderr.write(`check-reports: ${err.stack || err}\n`);
  process.exit(1);
});
