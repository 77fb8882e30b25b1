// The CesiumJS page served by `theatergen view` (cli/view.hpp). Kept as one raw string so the
// binary needs no data files besides CesiumJS itself.
#include "cli/view.hpp"

namespace tg {

namespace {

// The page (data, not code: the function below only hands it out).
constexpr const char kViewPage[] = R"HTML(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>theatergen view</title>
<script>window.CESIUM_BASE_URL = "/cesium/";</script>
<script src="/cesium/Cesium.js"></script>
<link href="/cesium/Widgets/widgets.css" rel="stylesheet">
<style>
  html, body, #viewer { width: 100%; height: 100%; margin: 0; padding: 0; overflow: hidden; background: #000; }
  #info { position: absolute; top: 8px; left: 8px; max-width: 40%; max-height: 80%; overflow: auto; padding: 6px 10px;
          background: rgba(30, 30, 30, 0.85); color: #eee; font: 12px sans-serif; border-radius: 4px; display: none; }
  #info table { border-collapse: collapse; } #info td { padding: 1px 6px; border-bottom: 1px solid #444; }
  #status { position: absolute; bottom: 8px; left: 8px; color: #ccc; font: 12px sans-serif; }
  #lostool { position: absolute; top: 8px; right: 8px; display: none; padding: 4px 10px; font: 12px sans-serif;
             background: rgba(30, 30, 30, 0.85); color: #eee; border: 1px solid #666; border-radius: 4px; cursor: pointer; }
  #lostool.on, #vstool.on { background: #2a6; color: #fff; }
  #vstool { position: absolute; top: 8px; right: 104px; display: none; padding: 4px 10px; font: 12px sans-serif;
            background: rgba(30, 30, 30, 0.85); color: #eee; border: 1px solid #666; border-radius: 4px; cursor: pointer; }
  #vsopts { position: absolute; top: 36px; right: 8px; display: none; padding: 4px 8px; font: 12px sans-serif;
            background: rgba(30, 30, 30, 0.85); color: #eee; border-radius: 4px; }
  #vsopts input { width: 56px; margin-left: 4px; }
  #vsopts label { display: block; margin: 2px 0; text-align: right; }
</style>
</head>
<body>
<div id="viewer"></div>
<div id="info"></div>
<div id="status">loading...</div>
<button id="lostool" title="click two points of the theater: the sight line between eyes above the ground">Line of sight</button>
<button id="vstool" title="click a point of the theater: the cells visible from an observer there, draped green (visible) and red (hidden)">Viewshed</button>
<div id="vsopts">
  <label>radius, m<input id="vs_radius" type="number" value="200" min="1" step="10"></label>
  <label>observer, m<input id="vs_observer" type="number" value="1.8" step="0.1"></label>
  <label>target, m<input id="vs_target" type="number" value="0" min="0" step="0.1"></label>
</div>
<script>
"use strict";
// State read by tools/cesium-check.mjs (the headless-Chromium harness).
const tg = window.theatergenView = {
  ready: false,          // everything listed in scene.json was created (or failed)
  settled: false,        // ready, and every tileset fired allTilesLoaded at least once (models: ready)
  tilesLoaded: 0,        // tileLoad events
  tilesets: 0, models: 0,
  failures: [],          // tileFailed events, model errors, tilesets/models that could not be created
  errors: [],            // uncaught page errors and rejected promises
  picked: null,          // properties of the last clicked feature
  // The offline base layer (CesiumJS's own NaturalEarthII, served from /cesium/Assets): imagery
  // layers on the globe, its tiles loaded and failed.
  baseLayer: { layers: 0, ready: false, tilesLoaded: 0, errors: [] },
  scene: null,
  times: {}              // ms since page start: created, loaded, settled
};
tg.times.cesiumLoaded = performance.now();
window.addEventListener("error", e => tg.errors.push(String(e.message || e)));
window.addEventListener("unhandledrejection", e => tg.errors.push("unhandled rejection: " + String(e.reason && e.reason.message || e.reason)));
const statusEl = document.getElementById("status");
function status(text) { statusEl.textContent = text; }

// No Cesium ion, no network: the base layer is the Natural Earth II imagery CesiumJS ships in its
// Assets (added in main), ellipsoid terrain, CesiumJS's own sky box (Assets/Textures/SkyBox) and
// sky atmosphere. "?backdrop=off" leaves all three out (a bare dark globe under a black sky:
// about twice the frame rate in software WebGL).
const backdrop = new URLSearchParams(location.search).get("backdrop") !== "off";
tg.backdrop = backdrop;
Cesium.Ion.defaultAccessToken = "";
const viewer = new Cesium.Viewer("viewer", {
  baseLayer: false, baseLayerPicker: false, geocoder: false, homeButton: false, sceneModePicker: false,
  navigationHelpButton: false, animation: false, timeline: false, fullscreenButton: false, infoBox: false,
  selectionIndicator: false, terrainProvider: new Cesium.EllipsoidTerrainProvider(),
  skyBox: backdrop ? undefined : false, skyAtmosphere: backdrop ? undefined : false,
  contextOptions: { webgl: { preserveDrawingBuffer: true } }
});
const scene = viewer.scene;
window.theatergenViewer = viewer;  // for scripts (kept out of theatergenView, which is plain data)
tg.times.viewer = performance.now();
scene.globe.baseColor = Cesium.Color.fromCssColorString("#202428");
scene.globe.showGroundAtmosphere = false;
scene.globe.enableLighting = false;
scene.backgroundColor = Cesium.Color.BLACK;
scene.fog.enabled = false;
if (scene.sun) scene.sun.show = false;
if (scene.moon) scene.moon.show = false;
viewer.cesiumWidget.creditContainer.style.display = "none";

// The base layer: a TMS pyramid (levels 0-2, EPSG:4326) under /cesium/Assets/Textures. Its tile
// requests are counted (tg.baseLayer); a failure is recorded, not fatal.
async function addBaseLayer() {
  try {
    const provider = await Cesium.TileMapServiceImageryProvider.fromUrl(Cesium.buildModuleUrl("Assets/Textures/NaturalEarthII"));
    const request = provider.requestImage.bind(provider);
    provider.requestImage = (x, y, level, req) => {
      const p = request(x, y, level, req);
      if (p) p.then(() => tg.baseLayer.tilesLoaded++, e => tg.baseLayer.errors.push("tile " + level + "/" + x + "/" + y + ": " + String(e && e.message || e)));
      return p;
    };
    provider.errorEvent.addEventListener(e => tg.baseLayer.errors.push(String(e && e.message || e)));
    viewer.imageryLayers.add(new Cesium.ImageryLayer(provider), 0);
    tg.baseLayer.ready = true;
  } catch (e) {
    tg.baseLayer.errors.push("base layer: " + String(e && e.message || e));
  }
  tg.baseLayer.layers = viewer.imageryLayers.length;
}

// Hides (false) or shows (true) the backdrop: base layer, sky box and atmosphere; resolves a few
// frames later. tools/cesium-check.mjs measures the theater's own pixels on the bare globe.
window.theatergenBackdrop = show => new Promise(resolve => {
  for (let i = 0; i < viewer.imageryLayers.length; i++) {
    const layer = viewer.imageryLayers.get(i);
    if (!layer.theatergenOwn) layer.show = show;  // the theater's own image pyramid stays
  }
  if (scene.skyBox) scene.skyBox.show = show;
  if (scene.skyAtmosphere) scene.skyAtmosphere.show = show;
  let frames = 0;
  const f = () => { if (++frames >= 3) { scene.postRender.removeEventListener(f); resolve(); } };
  scene.postRender.addEventListener(f);
});

function showProperties(props) {
  const info = document.getElementById("info");
  if (!props) { info.style.display = "none"; return; }
  let html = "<table>";
  for (const [k, v] of Object.entries(props)) html += "<tr><td>" + k + "</td><td>" + String(v) + "</td></tr>";
  info.innerHTML = html + "</table>";
  info.style.display = "block";
}
// The line-of-sight tool (with `theatergen view --description FILE`): two clicks on the theater
// give two points; the page asks the server's /los (the full-resolution DEM, as `theatergen
// query los`) for a sight line between eyes `?eye=` metres (1.8) above the ground there, and draws
// it green (visible) or red with the obstruction marked yellow. Clicked points go back to the map
// CRS through the inverse of the placement the theater is drawn with (scene.json's model "matrix"
// and "frame", or the tileset's root transform and extras), and the answer's points, asked in that
// CRS, come back the same way, so the line sits where the theater is drawn.
const los = tg.los = { available: false, enabled: false, clicks: [], lines: [], errors: [] };
const eye = Number(new URLSearchParams(location.search).get("eye") || 1.8);
let losFrame = null;  // { crs, origin, unit, vunit, matrix (frame -> ECEF), inverse }
let losLines = null;  // the drawn lines (kept out of tg.los, which is plain data)
const losButton = document.getElementById("lostool");
window.theatergenLos = on => {
  if (on && vs.enabled) window.theatergenViewshed(false);
  los.enabled = on && los.available;
  los.clicks = [];
  losButton.classList.toggle("on", los.enabled);
  status(los.enabled ? "line of sight: click the first point" : "");
};
losButton.addEventListener("click", () => window.theatergenLos(!los.enabled));
function toMap(ecef) {
  const l = Cesium.Matrix4.multiplyByPoint(losFrame.inverse, ecef, new Cesium.Cartesian3());
  return [l.x / losFrame.unit + losFrame.origin[0], l.y / losFrame.unit + losFrame.origin[1], l.z / losFrame.vunit + losFrame.origin[2]];
}
function toEcef(p) {
  const l = new Cesium.Cartesian3((p[0] - losFrame.origin[0]) * losFrame.unit, (p[1] - losFrame.origin[1]) * losFrame.unit,
                                  (p[2] - losFrame.origin[2]) * losFrame.vunit);
  return Cesium.Matrix4.multiplyByPoint(losFrame.matrix, l, new Cesium.Cartesian3());
}
async function losClick(position) {
  const ecef = scene.pickPositionSupported ? scene.pickPosition(position) : undefined;
  if (!ecef) { status("line of sight: that is not on the theater"); return; }
  los.clicks.push(toMap(ecef));
  if (los.clicks.length < 2) { status("line of sight: click the second point"); return; }
  const [a, b] = los.clicks;
  los.clicks = [];
  const body = { from: [a[0], a[1], eye], to: [b[0], b[1], eye], above_ground: true, crs: losFrame.crs };
  try {
    const res = await fetch(tg.scene.query.los, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    const j = await res.json();
    if (!res.ok) throw new Error(j.error + (j.hint ? " (" + j.hint + ")" : ""));
    const p = j.in_asked_crs;
    const line = { visible: j.visible, length: j.length, from: p.from, to: p.to, obstruction: p.obstruction || null,
                   distance: j.obstruction ? j.obstruction.distance : null, color: j.visible ? "green" : "red" };
    // a PolylineCollection: drawn at once (polyline entities wait for geometry workers)
    if (!losLines) losLines = scene.primitives.add(new Cesium.PolylineCollection());
    losLines.add({ positions: [toEcef(p.from), toEcef(p.to)], width: 4,
                        material: Cesium.Material.fromType("Color", { color: j.visible ? Cesium.Color.LIME : Cesium.Color.RED }) });
    if (p.obstruction)
      viewer.entities.add({ position: toEcef(p.obstruction), point: { pixelSize: 12, color: Cesium.Color.YELLOW, outlineColor: Cesium.Color.BLACK,
                                                                         outlineWidth: 2, disableDepthTestDistance: Number.POSITIVE_INFINITY } });
    los.lines.push(line);
    status("line of sight: " + (j.visible ? "visible" : "blocked by the " + j.obstruction.blocked_by.kind + " at " + j.obstruction.distance.toFixed(1) + " m") +
           ", " + j.length.toFixed(1) + " m");
  } catch (e) {
    los.errors.push(String(e && e.message || e));
    status("line of sight: " + String(e && e.message || e));
  }
}

// The viewshed tool (with `theatergen view --description FILE`): a click on the theater asks the
// server's /viewshed for the cells visible from an observer there (radius, observer and target
// heights from the panel's inputs; `?lift=` metres over the surface, the server's default 0.5),
// with the draped overlay (docs/queries.md): a GLB of the surface within the radius, green
// translucent where visible, red where hidden, in the frame the theater is drawn in (crs and
// origin of losFrame), drawn with the theater's own model matrix, over a GLB as over 3D Tiles.
// The observer is marked white; the status line gives the counts.
const vs = tg.viewshed = { available: false, enabled: false, results: [], errors: [], ready: false };
const lift = new URLSearchParams(location.search).get("lift");
let vsOverlay = null, vsMarker = null;
const vsButton = document.getElementById("vstool"), vsOpts = document.getElementById("vsopts");
window.theatergenViewshed = (on, params) => {
  if (on && los.enabled) window.theatergenLos(false);
  vs.enabled = on && vs.available;
  for (const [k, v] of Object.entries(params || {})) { const el = document.getElementById("vs_" + k); if (el) el.value = String(v); }
  vsButton.classList.toggle("on", vs.enabled);
  vsOpts.style.display = vs.enabled ? "block" : "none";
  status(vs.enabled ? "viewshed: click the observer" : "");
};
vsButton.addEventListener("click", () => window.theatergenViewshed(!vs.enabled));
async function vsClick(position) {
  const ecef = scene.pickPositionSupported ? scene.pickPosition(position) : undefined;
  if (!ecef) { status("viewshed: that is not on the theater"); return; }
  const p = toMap(ecef);
  const value = id => Number(document.getElementById(id).value);
  const body = { at: [p[0], p[1]], radius: value("vs_radius"), observer_height: value("vs_observer"), target_height: value("vs_target"),
                 crs: losFrame.crs, overlay_origin: losFrame.origin };
  if (lift !== null) body.overlay_lift = Number(lift);
  vs.ready = false;
  status("viewshed: asking...");
  try {
    const res = await fetch(tg.scene.query.viewshed, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    const j = await res.json();
    if (!res.ok) throw new Error(j.error + (j.hint ? " (" + j.hint + ")" : ""));
    // the files stay out of tg.viewshed (plain, small data): window.theatergenViewshedFiles
    window.theatergenViewshedFiles = { geotiff: j.geotiff_base64, glb: j.overlay_glb_base64 };
    delete j.geotiff_base64;
    delete j.overlay_glb_base64;
    const bytes = Uint8Array.from(atob(window.theatergenViewshedFiles.glb), c => c.charCodeAt(0));
    if (vsOverlay) scene.primitives.remove(vsOverlay);
    if (vsMarker) viewer.entities.remove(vsMarker);
    vsOverlay = scene.primitives.add(await Cesium.Model.fromGltfAsync({ gltf: bytes, modelMatrix: losFrame.matrix, upAxis: Cesium.Axis.Y, forwardAxis: Cesium.Axis.X }));
    await new Promise(resolve => vsOverlay.readyEvent.addEventListener(() => resolve()));
    vsMarker = viewer.entities.add({ position: toEcef(j.in_asked_crs.observer), point: { pixelSize: 10, color: Cesium.Color.WHITE, outlineColor: Cesium.Color.BLACK,
                                                                                          outlineWidth: 2, disableDepthTestDistance: Number.POSITIVE_INFINITY } });
    const o = j.overlay, n = o.visible_cells + o.hidden_cells;
    vs.results.push({ at: j.in_asked_crs.at, observer: j.in_asked_crs.observer, radius: j.radius, observer_height: j.observer_height,
                      target_height: j.target_height, visible_cells: o.visible_cells, hidden_cells: o.hidden_cells, overlay: o, answer: j });
    vs.ready = true;
    status("viewshed: " + o.visible_cells + " of " + n + " cells visible (" + (100 * o.visible_cells / Math.max(1, n)).toFixed(1) + " %) within " + j.radius + " m");
  } catch (e) {
    vs.errors.push(String(e && e.message || e));
    status("viewshed: " + String(e && e.message || e));
  }
}

// Click: the attributes of a building (EXT_structural_metadata through EXT_mesh_features), or a
// point of the line-of-sight tool.
new Cesium.ScreenSpaceEventHandler(scene.canvas).setInputAction(click => {
  if (los.enabled) { losClick(click.position); return; }
  if (vs.enabled) { vsClick(click.position); return; }
  const f = scene.pick(click.position);
  if (f && typeof f.getPropertyIds === "function") {
    const props = {};
    for (const id of f.getPropertyIds()) props[id] = f.getProperty(id);
    tg.picked = props;
    showProperties(props);
  } else {
    tg.picked = null;
    showProperties(null);
  }
}, Cesium.ScreenSpaceEventType.LEFT_CLICK);

async function main() {
  if (backdrop) await addBaseLayer();
  const desc = await (await fetch("/scene.json")).json();
  tg.scene = desc;
  tg.times.firstFrame = await new Promise(resolve => { const f = () => { scene.postRender.removeEventListener(f); resolve(performance.now()); }; scene.postRender.addEventListener(f); });
  const spheres = [];
  const pending = [];
  const tilesets = [];
  for (const t of desc.tilesets || []) {
    tg.tilesets++;
    try {
      const tileset = await Cesium.Cesium3DTileset.fromUrl(t.url, { maximumScreenSpaceError: 4 });
      tileset.tileLoad.addEventListener(() => tg.tilesLoaded++);
      tileset.tileFailed.addEventListener(e => tg.failures.push({ url: e.url, message: String(e.message) }));
      pending.push(new Promise(resolve => tileset.allTilesLoaded.addEventListener(() => resolve())));
      scene.primitives.add(tileset);
      tilesets.push(tileset);
      const x = tileset.extras;
      if (!losFrame && x && x.crs && x.origin) {  // content in the root's frame: (x - origin) metres, y-up turned z-up
        const matrix = Cesium.Matrix4.clone(tileset.root.computedTransform);
        losFrame = { crs: String(x.crs), origin: x.origin, unit: 1, vunit: 1, matrix, inverse: Cesium.Matrix4.inverse(matrix, new Cesium.Matrix4()) };
      }
      spheres.push(tileset.boundingSphere);
    } catch (e) {
      tg.failures.push({ url: t.url, message: "tileset: " + String(e && e.message || e) });
    }
  }
  for (const m of desc.models || []) {
    tg.models++;
    try {
      // As 3D Tiles content: glTF y-up turned z-up (x east, -z north), nothing more. Cesium's
      // default forwardAxis (Z) for bare models would also turn +x to north.
      const model = await Cesium.Model.fromGltfAsync({ url: m.url, modelMatrix: Cesium.Matrix4.fromArray(m.matrix),
                                                       upAxis: Cesium.Axis.Y, forwardAxis: Cesium.Axis.X });
      model.errorEvent.addEventListener(e => tg.failures.push({ url: m.url, message: String(e && e.message || e) }));
      scene.primitives.add(model);
      if (!losFrame && m.frame) {
        const matrix = Cesium.Matrix4.fromArray(m.matrix);
        losFrame = { crs: m.frame.crs, origin: m.frame.origin, unit: m.frame.unit, vunit: m.frame.vunit, matrix,
                     inverse: Cesium.Matrix4.inverse(matrix, new Cesium.Matrix4()) };
      }
      pending.push(new Promise(resolve => model.readyEvent.addEventListener(() => { spheres.push(model.boundingSphere); resolve(); })));
    } catch (e) {
      tg.failures.push({ url: m.url, message: "model: " + String(e && e.message || e) });
    }
  }
  // A quantized-mesh terrain (layer.json) and its image pyramid (TMS), draped by CesiumJS.
  if (desc.terrain) {
    const t = desc.terrain;
    tg.terrain = { tilesRequested: 0, tilesLoaded: 0, imagery: false };
    try {
      const provider = await Cesium.CesiumTerrainProvider.fromUrl(t.url, { requestVertexNormals: true, requestWaterMask: true });
      const request = provider.requestTileGeometry.bind(provider);
      provider.requestTileGeometry = (x, y, level, req) => {
        const p = request(x, y, level, req);
        if (p) {
          tg.terrain.tilesRequested++;
          p.then(() => tg.terrain.tilesLoaded++,
                 e => tg.failures.push({ url: t.url + level + "/" + x + "/" + y + ".terrain", message: String(e && e.message || e) }));
        }
        return p;
      };
      provider.errorEvent.addEventListener(e => tg.failures.push({ url: t.url, message: "terrain: " + String(e && e.message || e) }));
      viewer.terrainProvider = provider;
      if (t.imagery) {
        const imagery = await Cesium.TileMapServiceImageryProvider.fromUrl(t.imagery);
        imagery.errorEvent.addEventListener(e => tg.failures.push({ url: t.imagery, message: "imagery: " + String(e && e.message || e) }));
        const layer = viewer.imageryLayers.addImageryProvider(imagery);
        layer.theatergenOwn = true;
        tg.terrain.imagery = true;
      }
      const e = t.extent;
      spheres.push(Cesium.BoundingSphere.fromRectangle3D(Cesium.Rectangle.fromDegrees(e[0], e[1], e[2], e[3]), Cesium.Ellipsoid.WGS84, t.maxHeight));
    } catch (e) {
      tg.failures.push({ url: t.url, message: "terrain: " + String(e && e.message || e) });
    }
  }
  los.available = Boolean(desc.query && losFrame);
  if (los.available) losButton.style.display = "block";
  vs.available = Boolean(desc.query && desc.query.viewshed && losFrame);
  if (vs.available) vsButton.style.display = "block";
  tg.ready = true;
  tg.times.created = performance.now();
  // Frame everything once the first bounding volumes are known (models know theirs when ready).
  const frame = () => {
    if (spheres.length === 0) return;
    const s = Cesium.BoundingSphere.fromBoundingSpheres(spheres);
    viewer.camera.flyToBoundingSphere(s, { duration: 0, offset: new Cesium.HeadingPitchRange(0, -0.6, s.radius * 2.2) });
  };
  frame();
  await Promise.all(pending.map(p => Promise.race([p, new Promise(r => setTimeout(r, 120000))])));
  tg.times.loaded = performance.now();
  frame();
  // After the camera moved, tilesets load the tiles of the new view: wait for that too.
  await new Promise(resolve => {
    let frames = 0;
    const check = () => {
      frames++;
      // The base layer: its first tiles, not the whole globe at full resolution (slow in
      // software WebGL, and the globe shows coarser imagery until the finer loads).
      const baseLoading = tg.baseLayer.ready && tg.baseLayer.tilesLoaded === 0 && tg.baseLayer.errors.length === 0;
      const loading = tilesets.some(t => !t.tilesLoaded) || baseLoading || (desc.terrain && !scene.globe.tilesLoaded);
      if (frames >= 3 && !loading) { scene.postRender.removeEventListener(check); resolve(); }
    };
    scene.postRender.addEventListener(check);
  });
  tg.settled = true;
  tg.times.settled = performance.now();
  status((desc.terrain ? "terrain, " : "") + (desc.tilesets || []).length + " tileset(s), " + (desc.models || []).length + " model(s), " + tg.tilesLoaded +
         " tile(s) loaded, " + tg.failures.length + " failure(s)");
}
main().catch(e => { tg.errors.push("main: " + String(e && e.message || e)); tg.ready = true; tg.settled = true; });
</script>
</body>
</html>
)HTML";

}  // namespace

const char* viewPageHtml() { return kViewPage; }

}  // namespace tg
