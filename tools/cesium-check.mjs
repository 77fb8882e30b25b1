#!/usr/bin/env node
// Headless-Chromium check of a `theatergen view` page (CesiumJS): loads it, waits until every
// tileset / model is loaded (tilesLoaded / allTilesLoaded, model ready; with a timeout), counts
// tile load failures (tileFailed, model errors) and page errors, takes a screenshot and prints
// one JSON report on stdout.
//
//   node tools/cesium-check.mjs TARGET [--screenshot out.png] [--timeout 90000] [--width 640]
//        [--height 480] [--chromium /usr/bin/chromium] [--theatergen PATH] [--click X,Y] [--range F]
//        [--backdrop on|off] [--landcover-colours on [--landcover-screenshot FILE] [--landcover-property ID]]
//
// TARGET: the page URL (http://127.0.0.1:PORT/), or a folder / tileset.json / .glb, in which case
// this script starts `theatergen view TARGET --port 0` itself (--theatergen, $THEATERGEN, else
// build/release/src/cli/theatergen of this source tree) and stops it at the end.
// --range F moves the camera along its view to F times its distance (0.1 close, 4 far) once loaded.
// --click "X,Y[;X,Y...]" clicks these pixels once loaded, in order, until one picks a feature, and
// reports its properties (picked) and where (pickedAt). --click-world "X,Y,Z[;...]" does the same
// at the pixels where these ECEF points (metres, EPSG:4978) are drawn, tried before --click.
// --backdrop off: the page without base layer, sky box and atmosphere (its "?backdrop=off").
// --los "X,Y,Z;X,Y,Z" (ECEF metres): the line-of-sight tool switched on (a page served with
// `view --description`), a click where each point is drawn, then the page's answer (report.los:
// lines, errors) and the line's pixels in a screenshot after it (report.losPixels: red, green,
// yellow counts; --los-screenshot FILE saves it).
// --viewshed "X,Y,Z" (ECEF metres): the viewshed tool switched on (`view --description`), its
// inputs set from --viewshed-radius, --viewshed-observer, --viewshed-target (metres; else the
// page's defaults), a click where the point is drawn, then the page's answer (report.viewshed:
// results, errors) and, in a screenshot once the overlay is drawn (--viewshed-screenshot FILE),
// the pixels that turned to the overlay's colours (report.viewshedPixels: green, red: green or
// red there and not before the click). --viewshed-probe "X,Y,Z[;...]": report.viewshedProbes[i]
// = { point, pixel, before: [r, g, b], after: [r, g, b], colour: "green" | "red" | "other" } at
// the pixel where each point is drawn. --viewshed-tiff FILE / --viewshed-glb FILE save the
// answer's GeoTIFF and overlay GLB.
//
// --landcover-colours on: after the screenshots, every model and tileset gets a CustomShader that
// draws it unlit in the colour of its EXT_structural_metadata property `landcover_class` (the land
// cover property texture: class k in PALETTE[k], 0 "none" as is); report.landcoverPixels[k] =
// {count, meanX, meanY} of the pixels of colour k (k = 1..6) in one more screenshot (saved to
// --landcover-screenshot FILE when given). Only for models with
// land cover: the shader reads that property. --landcover-property ID[,ID...] reads these
// properties of the property texture instead, one screenshot each (a second land cover layer:
// "<layer>_class", e.g. landcover_class,soil_class): report.landcoverPixelsBy[ID], and
// landcoverPixels the first one's; the screenshots after the first are FILE.<ID>.png.
//
// TARGET may also be a folder or layer.json of quantized-mesh terrain: the page then uses
// CesiumTerrainProvider with its image pyramid, and waits for the globe's tiles as well.
//
// Report: { ok, url, tilesets, models, tilesLoaded, settled, renderErrors, terrain: {tilesRequested, tilesLoaded,
//           imagery} (quantized-mesh only), failures: [{url, message}],
//           pageErrors: [...], consoleErrors: [...], nonBackgroundFraction, nonBackgroundMean,
//           backdropFraction,
//           baseLayer: {layers, ready, tilesLoaded, errors}, externalRequests: [...], screenshot,
//           picked, seconds, timedOut }
// nonBackgroundFraction is measured with the page's backdrop (base layer, sky box, atmosphere)
// hidden, so it counts the theater's own pixels (nonBackgroundMean: their mean [r, g, b]);
// backdropFraction is the same measure on the
// page as shown (the saved screenshot). Requests to any other origin than the page's are
// aborted and listed in externalRequests: the page must work offline.
// renderErrors: the console errors of CesiumJS's render loop ("An error occurred while rendering.
// Rendering has stopped.", e.g. a shader that failed to compile).
// ok = settled && no failure && no page error && no render error && no base layer error && no external request &&
//      nonBackgroundFraction > 0.01.
// Exit status: 0 ok, 1 not ok, 2 the check itself could not run (no browser, no page...).
// WebGL is software (SwiftShader through ANGLE): no GPU needed.
import { spawn } from "node:child_process";
import fs from "node:fs";
import path from "node:path";
import zlib from "node:zlib";
import { fileURLToPath } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const opt = { timeout: 90000, width: 640, height: 480, chromium: "/usr/bin/chromium", screenshot: "", theatergen: "", click: "", "click-world": "",
              los: "", "los-screenshot": "",
              viewshed: "", "viewshed-radius": "", "viewshed-observer": "", "viewshed-target": "", "viewshed-probe": "",
              "viewshed-screenshot": "", "viewshed-tiff": "", "viewshed-glb": "",
              backdrop: "on", range: 1, "landcover-colours": "off", "landcover-screenshot": "",
              "landcover-property": "landcover_class" };
let target = "";
for (let i = 0; i < args.length; i++) {
  const a = args[i];
  if (a.startsWith("--")) {
    const k = a.slice(2);
    if (!(k in opt)) fail(`unknown option ${a}`);
    opt[k] = typeof opt[k] === "number" ? Number(args[++i]) : args[++i];
  } else target = a;
}
if (!target) fail("usage: cesium-check.mjs URL|FOLDER|tileset.json|model.glb [--screenshot out.png] [--timeout ms]");

function fail(message) {
  process.stdout.write(JSON.stringify({ ok: false, harnessError: message }) + "\n");
  process.exit(2);
}

// Waits until the view is still: every tileset reports tilesLoaded in 8 rendered frames in a row,
// and for at least 1.5 s (CesiumJS defers the tiles at the edges of the view for a while after the
// camera moved, foveatedTimeDelay, and loads them asynchronously: a view that looks loaded for one
// frame may still refine). Marks the report timed out after 60 s (also when the scene stopped rendering).
async function waitStable(page, report) {
  const still = await page.evaluate(() => new Promise(resolve => {
    const v = window.theatergenViewer;
    if (!v) return resolve(true);
    const s = v.scene, t0 = performance.now();
    let run = 0, since = performance.now();
    const check = () => {
      let loaded = true;
      for (let i = 0; i < s.primitives.length; i++) if (s.primitives.get(i).tilesLoaded === false) loaded = false;
      // a quantized-mesh terrain: the globe's tiles (terrain and imagery) too
      if (window.theatergenView && window.theatergenView.terrain && !s.globe.tilesLoaded) loaded = false;
      if (!loaded) { run = 0; since = performance.now(); }
      else run++;
      const now = performance.now();
      if ((run >= 8 && now - since >= 1500) || now - t0 > 60000) {
        s.postRender.removeEventListener(check);
        resolve(now - t0 <= 60000);
      }
    };
    s.postRender.addEventListener(check);
    // a scene that stopped rendering (a render error) sends no postRender: give up after 60 s all the same
    setTimeout(() => { s.postRender.removeEventListener(check); resolve(false); }, 60000);
  }));
  if (!still) report.timedOut = true;
}

// ---- a minimal PNG decoder (8-bit RGB/RGBA, non-interlaced: what Chromium writes) -------------
function decodePng(buf) {
  let pos = 8, width = 0, height = 0, colorType = 0, bitDepth = 0;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos);
    const type = buf.toString("ascii", pos + 4, pos + 8);
    const data = buf.subarray(pos + 8, pos + 8 + len);
    if (type === "IHDR") { width = data.readUInt32BE(0); height = data.readUInt32BE(4); bitDepth = data[8]; colorType = data[9]; }
    else if (type === "IDAT") idat.push(data);
    else if (type === "IEND") break;
    pos += 12 + len;
  }
  if (bitDepth !== 8 || (colorType !== 2 && colorType !== 6)) throw new Error(`unsupported PNG (depth ${bitDepth}, colour type ${colorType})`);
  const bpp = colorType === 6 ? 4 : 3, stride = width * bpp;
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const out = Buffer.alloc(height * stride);
  for (let y = 0; y < height; y++) {
    const f = raw[y * (stride + 1)], src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const row = out.subarray(y * stride, (y + 1) * stride), prev = y > 0 ? out.subarray((y - 1) * stride, y * stride) : null;
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? row[x - bpp] : 0, b = prev ? prev[x] : 0, c = prev && x >= bpp ? prev[x - bpp] : 0;
      let v = src[x];
      if (f === 1) v += a;
      else if (f === 2) v += b;
      else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) { const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c); v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c; }
      row[x] = v & 255;
    }
  }
  return { width, height, bpp, pixels: out };
}

// Pixels differing from both backgrounds the page sets (black space, globe #202428) by more than a
// small tolerance, over all pixels.
function nonBackgroundFraction(png) { return nonBackground(png).fraction; }
// The same, with the mean colour [r, g, b] of those pixels (null when there is none).
function nonBackground(png) {
  const bgs = [[0, 0, 0], [0x20, 0x24, 0x28]];
  let n = 0;
  const sum = [0, 0, 0];
  const total = png.width * png.height;
  for (let i = 0; i < total; i++) {
    const r = png.pixels[i * png.bpp], g = png.pixels[i * png.bpp + 1], b = png.pixels[i * png.bpp + 2];
    if (bgs.every(([R, G, B]) => Math.abs(r - R) + Math.abs(g - G) + Math.abs(b - B) > 24)) { n++; sum[0] += r; sum[1] += g; sum[2] += b; }
  }
  return { fraction: total ? n / total : 0, mean: n ? sum.map(s => Number((s / n).toFixed(1))) : null };
}

// Land cover class colours (--landcover-colours): class k drawn in PALETTE[k] (k >= 1, modulo 6).
const PALETTE = [null, [255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 0], [255, 0, 255], [0, 255, 255]];
function landcoverPixels(png) {
  const out = PALETTE.map(() => ({ count: 0, meanX: 0, meanY: 0 }));
  for (let i = 0; i < png.width * png.height; i++) {
    const r = png.pixels[i * png.bpp], g = png.pixels[i * png.bpp + 1], b = png.pixels[i * png.bpp + 2];
    for (let k = 1; k < PALETTE.length; k++) {
      const [R, G, B] = PALETTE[k];
      if (Math.abs(r - R) + Math.abs(g - G) + Math.abs(b - B) <= 30) {
        out[k].count++; out[k].meanX += i % png.width; out[k].meanY += Math.floor(i / png.width);
        break;
      }
    }
  }
  for (const o of out) if (o.count) { o.meanX = Number((o.meanX / o.count).toFixed(1)); o.meanY = Number((o.meanY / o.count).toFixed(1)); }
  return out;
}

// ---- the server, when given a path -------------------------------------------------------------
// The screen position of an ECEF point (null when not on screen).
function windowOf(page, [X, Y, Z]) {
  return page.evaluate(([a, b, c]) => {
    const p = Cesium.SceneTransforms.worldToWindowCoordinates(window.theatergenViewer.scene, new Cesium.Cartesian3(a, b, c));
    return p ? [p.x, p.y] : null;
  }, [X, Y, Z]);
}

// The overlay's colours: translucent green or red over the theater (docs/view.md).
function overlayColour([r, g, b]) {
  if (g > r + 40 && g > b + 40) return "green";
  if (r > g + 40 && r > b + 40) return "red";
  return "other";
}

function rgbAt(img, x, y) {
  const i = (Math.min(img.height - 1, Math.max(0, Math.round(y))) * img.width + Math.min(img.width - 1, Math.max(0, Math.round(x)))) * img.bpp;
  return [img.pixels[i], img.pixels[i + 1], img.pixels[i + 2]];
}

// --viewshed: the page's viewshed tool, one click (see the header).
async function viewshedTool(page, report) {
  const params = {};
  for (const k of ["radius", "observer", "target"]) if (opt["viewshed-" + k] !== "") params[k] = Number(opt["viewshed-" + k]);
  const on = await page.evaluate(p => { if (window.theatergenViewshed) window.theatergenViewshed(true, p); return window.theatergenView.viewshed && window.theatergenView.viewshed.enabled; }, params);
  if (!on) { report.pageErrors.push("--viewshed: the page has no viewshed tool (serve it with `theatergen view --description FILE`)"); return; }
  const point = opt.viewshed.split(",").map(Number);
  const px = await windowOf(page, point);
  if (!px) { report.pageErrors.push(`--viewshed ${opt.viewshed}: not on screen`); return; }
  const before = decodePng(await page.screenshot({ type: "png" }));
  await page.mouse.click(px[0], px[1]);
  try {
    await page.waitForFunction(() => { const v = window.theatergenView.viewshed; return v.ready || v.errors.length > 0; }, null, { timeout: 60000, polling: 100 });
  } catch {
    report.pageErrors.push("--viewshed: no overlay drawn within 60 s after the click");
  }
  report.viewshed = await page.evaluate(() => window.theatergenView.viewshed);
  report.viewshedClick = [Math.round(px[0]), Math.round(px[1])];
  const files = await page.evaluate(() => window.theatergenViewshedFiles || null);
  if (files && opt["viewshed-tiff"] && files.geotiff) fs.writeFileSync(opt["viewshed-tiff"], Buffer.from(files.geotiff, "base64"));
  if (files && opt["viewshed-glb"] && files.glb) fs.writeFileSync(opt["viewshed-glb"], Buffer.from(files.glb, "base64"));
  await page.waitForTimeout(500);  // a few frames with the overlay
  await waitStable(page, report);
  const shot = await page.screenshot({ type: "png" });
  if (opt["viewshed-screenshot"]) fs.writeFileSync(opt["viewshed-screenshot"], shot);
  const after = decodePng(shot), counts = { green: 0, red: 0 };
  for (let y = 0; y < after.height; y++)
    for (let x = 0; x < after.width; x++) {
      const c = overlayColour(rgbAt(after, x, y));
      if (c !== "other" && overlayColour(rgbAt(before, x, y)) !== c) counts[c]++;
    }
  report.viewshedPixels = counts;
  report.viewshedProbes = [];
  for (const w of (opt["viewshed-probe"] ? opt["viewshed-probe"].split(";") : [])) {
    const pt = w.split(",").map(Number), at = await windowOf(page, pt);
    if (!at) { report.viewshedProbes.push({ point: pt, pixel: null }); continue; }
    const a = rgbAt(after, at[0], at[1]);
    report.viewshedProbes.push({ point: pt, pixel: [Math.round(at[0]), Math.round(at[1])], before: rgbAt(before, at[0], at[1]), after: a, colour: overlayColour(a) });
  }
}

async function startView(p) {
  const exe = opt.theatergen || process.env.THEATERGEN || path.join(here, "..", "build", "release", "src", "cli", "theatergen");
  if (!fs.existsSync(exe)) fail(`theatergen not found at ${exe} (pass --theatergen)`);
  const child = spawn(exe, ["view", p, "--port", "0"], { stdio: ["ignore", "pipe", "pipe"] });
  let log = "";
  const url = await new Promise((resolve) => {
    const timer = setTimeout(() => resolve(""), 20000);
    const onData = (d) => {
      log += d.toString();
      const m = log.match(/https?:\/\/\S+/);
      if (m) { clearTimeout(timer); resolve(m[0]); }
    };
    child.stdout.on("data", onData);
    child.stderr.on("data", onData);
    child.on("exit", () => { clearTimeout(timer); resolve(""); });
  });
  if (!url) { child.kill("SIGTERM"); fail(`theatergen view did not start: ${log.trim()}`); }
  return { url, child };
}

const t0 = Date.now();
let server = null;
let url = target;
if (!/^https?:\/\//.test(target)) { server = await startView(target); url = server.url; }
if (opt.backdrop === "off") url += (url.includes("?") ? "&" : "?") + "backdrop=off";

let chromium;
try {
  ({ chromium } = await import("playwright-core"));
} catch (e) {
  if (server) server.child.kill("SIGTERM");
  fail(`playwright-core is not installed (npm ci in tools/): ${e.message}`);
}
if (!fs.existsSync(opt.chromium)) { if (server) server.child.kill("SIGTERM"); fail(`no Chromium at ${opt.chromium} (apt-get install chromium)`); }

const report = { ok: false, url, tilesets: 0, models: 0, tilesLoaded: 0, settled: false, failures: [], pageErrors: [], consoleErrors: [], renderErrors: [],
                 nonBackgroundFraction: 0, backdropFraction: 0, baseLayer: null, externalRequests: [],
                 screenshot: opt.screenshot || null, picked: null, seconds: 0, timedOut: false };
let browser;
try {
  browser = await chromium.launch({
    executablePath: opt.chromium, headless: true,
    args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "--disable-dev-shm-usage"],
  });
  const page = await browser.newPage({ viewport: { width: opt.width, height: opt.height } });
  page.on("pageerror", (e) => report.pageErrors.push(String(e.message || e)));
  page.on("console", (m) => {
    if (m.type() !== "error") return;
    report.consoleErrors.push(m.text());
    if (/error occurred while rendering|failed to compile/i.test(m.text())) report.renderErrors.push(m.text());
  });
  page.on("requestfailed", (r) => report.consoleErrors.push(`request failed: ${r.url()} ${r.failure() ? r.failure().errorText : ""}`));
  const origin = new URL(url).origin;
  await page.route("**/*", (route) => {
    const u = route.request().url();
    if (/^(data|blob):/.test(u) || new URL(u).origin === origin) return route.continue();
    report.externalRequests.push(u);
    return route.abort();
  });
  await page.goto(url, { waitUntil: "load", timeout: opt.timeout });
  try {
    await page.waitForFunction(() => window.theatergenView && window.theatergenView.settled, null, { timeout: Math.max(1000, opt.timeout - (Date.now() - t0)), polling: 250 });
  } catch {
    report.timedOut = true;
  }
  await waitStable(page, report);
  if (opt.range !== 1) {
    // --range F: the camera moved along its view to F times its distance from the point it looks at
    await page.evaluate(f => {
      const v = window.theatergenViewer, c = v.camera, s = v.scene;
      const centre = new Cesium.Cartesian2(s.canvas.clientWidth / 2, s.canvas.clientHeight / 2);
      const target = s.pickPosition(centre) || s.globe.pick(c.getPickRay(centre), s);
      if (target) c.moveForward((1 - f) * Cesium.Cartesian3.distance(c.positionWC, target));
    }, opt.range);
    await waitStable(page, report);
  }
  const state = await page.evaluate(() => window.theatergenView || null);
  if (!state) report.pageErrors.push("the page has no window.theatergenView (not a theatergen view page?)");
  else Object.assign(report, { tilesets: state.tilesets, models: state.models, tilesLoaded: state.tilesLoaded, settled: state.settled,
                               terrain: state.terrain || null,
                               failures: state.failures, pageTimes: state.times, baseLayer: state.baseLayer });
  if (state) report.pageErrors.push(...state.errors);
  const png = await page.screenshot({ type: "png" });
  if (opt.screenshot) fs.writeFileSync(opt.screenshot, png);
  report.backdropFraction = Number(nonBackgroundFraction(decodePng(png)).toFixed(4));
  // The theater alone: the same view on the bare globe (dark grey) under a black sky.
  const bare = opt.backdrop !== "off" &&
               await page.evaluate(async () => { if (!window.theatergenBackdrop) return false; await window.theatergenBackdrop(false); return true; });
  const barePng = bare ? await page.screenshot({ type: "png" }) : png;
  if (bare) await page.evaluate(() => window.theatergenBackdrop(true));
  const theater = nonBackground(decodePng(barePng));
  report.nonBackgroundFraction = Number(theater.fraction.toFixed(4));
  report.nonBackgroundMean = theater.mean;
  if (opt["landcover-colours"] === "on") {
    const properties = opt["landcover-property"].split(",");
    report.landcoverPixelsBy = {};
    for (const [n, property] of properties.entries()) {
      if (!/^[A-Za-z_][A-Za-z0-9_]*$/.test(property)) fail(`--landcover-property ${property}: not a property id`);
      await page.evaluate(([palette, property]) => {
        const v = window.theatergenViewer, s = v.scene;
        const lines = palette.slice(1).map((c, i) =>
          `${i ? "else " : ""}if (k == ${i + 1}) material.diffuse = vec3(${c.map(x => (x / 255).toFixed(1)).join(", ")});`);
        const shader = new Cesium.CustomShader({
          lightingModel: Cesium.LightingModel.UNLIT,
          fragmentShaderText: `void fragmentMain(FragmentInput fsInput, inout czm_modelMaterial material) {
            int c = int(fsInput.metadata.${property});
            if (c > 0) { int k = 1 + (c - 1) - 6 * ((c - 1) / 6);
              ${lines.join("\n              ")} }
          }`,
        });
        for (let i = 0; i < s.primitives.length; i++) {
          const p = s.primitives.get(i);
          if ("customShader" in p) p.customShader = shader;
        }
      }, [PALETTE, property]);
      await page.waitForTimeout(1000);  // the shaders rebuilt
      await waitStable(page, report);
      const shot = await page.screenshot({ type: "png" });
      // --landcover-screenshot x.png: the first property's; the next ones x.<property>.png
      if (opt["landcover-screenshot"])
        fs.writeFileSync(n ? opt["landcover-screenshot"].replace(/(\.png)?$/, `.${property}.png`) : opt["landcover-screenshot"], shot);
      report.landcoverPixelsBy[property] = landcoverPixels(decodePng(shot));
    }
    report.landcoverPixels = report.landcoverPixelsBy[properties[0]];
  }

  const clicks = [];
  for (const w of (opt["click-world"] ? opt["click-world"].split(";") : [])) {
    const [X, Y, Z] = w.split(",").map(Number);
    const px = await page.evaluate(([a, b, c]) => {
      const v = window.theatergenViewer;
      const p = v && Cesium.SceneTransforms.worldToWindowCoordinates(v.scene, new Cesium.Cartesian3(a, b, c));
      return p ? [p.x, p.y] : null;
    }, [X, Y, Z]);
    if (px) clicks.push(px);
    else report.consoleErrors.push(`--click-world ${w}: not on screen`);
  }
  for (const xy of (opt.click ? opt.click.split(";") : [])) clicks.push(xy.split(",").map(Number));
  if (clicks.length) report.clicks = clicks.map(([x, y]) => [Math.round(x), Math.round(y)]);
  if (clicks.length) {
    for (const [x, y] of clicks) {
      await page.mouse.click(x, y);
      await page.waitForTimeout(50);
      report.picked = await page.evaluate(() => window.theatergenView.picked);
      if (report.picked) { report.pickedAt = [x, y]; break; }
    }
  }
  if (opt.los) {
    const on = await page.evaluate(() => { if (window.theatergenLos) window.theatergenLos(true); return window.theatergenView.los && window.theatergenView.los.enabled; });
    if (!on) report.pageErrors.push("--los: the page has no line-of-sight tool (serve it with `theatergen view --description FILE`)");
    else {
      const points = opt.los.split(";");
      for (let i = 0; i < points.length; i++) {
        const [X, Y, Z] = points[i].split(",").map(Number);
        const px = await page.evaluate(([a, b, c]) => {
          const p = Cesium.SceneTransforms.worldToWindowCoordinates(window.theatergenViewer.scene, new Cesium.Cartesian3(a, b, c));
          return p ? [p.x, p.y] : null;
        }, [X, Y, Z]);
        if (!px) { report.pageErrors.push(`--los ${points[i]}: not on screen`); break; }
        await page.mouse.click(px[0], px[1]);
        await page.waitForTimeout(100);
        if (i % 2 === 1) {  // a pair: its line drawn before the next pair's clicks (lines in order)
          try {
            await page.waitForFunction(n => { const l = window.theatergenView.los; return l.lines.length >= n || l.errors.length > 0; }, (i + 1) / 2,
                                       { timeout: 20000, polling: 100 });
          } catch {
            report.pageErrors.push(`--los: no line of sight drawn within 20 s after click ${i + 1}`);
            break;
          }
        }
      }
      report.los = await page.evaluate(() => window.theatergenView.los);
      await page.waitForTimeout(500);  // a few frames with the line
      const shot = await page.screenshot({ type: "png" });
      if (opt["los-screenshot"]) fs.writeFileSync(opt["los-screenshot"], shot);
      const img = decodePng(shot), counts = { red: 0, green: 0, yellow: 0 };
      for (let i = 0; i < img.width * img.height; i++) {
        const r = img.pixels[i * img.bpp], g = img.pixels[i * img.bpp + 1], b = img.pixels[i * img.bpp + 2];
        if (r > 200 && g < 70 && b < 70) counts.red++;
        else if (g > 200 && r < 70 && b < 70) counts.green++;
        else if (r > 200 && g > 200 && b < 70) counts.yellow++;
      }
      report.losPixels = counts;
    }
  }
  if (opt.viewshed) await viewshedTool(page, report);
} catch (e) {
  report.pageErrors.push(`harness: ${e.message}`);
} finally {
  if (browser) await browser.close();
  if (server) server.child.kill("SIGTERM");
}
report.seconds = (Date.now() - t0) / 1000;
report.ok = report.settled && !report.timedOut && report.failures.length === 0 && report.pageErrors.length === 0 &&
            report.renderErrors.length === 0 &&
            !(report.baseLayer && report.baseLayer.errors.length) && report.externalRequests.length === 0 && report.nonBackgroundFraction > 0.01;
process.stdout.write(JSON.stringify(report) + "\n");
process.exit(report.ok ? 0 : 1);
