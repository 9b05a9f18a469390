// The page around crates/web's wasm: the panel, the camera's input, glTF files opened or dropped,
// the frame loop, and the test mode (?frames=N: render N frames, publish the last as a PNG data
// URL in <pre id="result">, timings in <pre id="stats">, then title "glossy: done"). The settings'
// names and ranges are the wasm's (crates/web/src/config.rs); this file only passes them on.
import init, { open, modeNames } from './glossy_web.js';

const params = new URLSearchParams(location.search);
const testMode = params.has('frames');
const canvas = document.getElementById('canvas');
const panel = document.getElementById('panel');
const message = document.getElementById('message');
const result = document.getElementById('result');
const stats = document.getElementById('stats');
if (testMode) document.body.classList.add('test');

function text(error) {
  return String((error && error.message) || error);
}

function show(line, isError) {
  message.textContent = line;
  message.classList.toggle('error', Boolean(isError));
}

// Anything unexpected ends the test mode with its message (a test then fails on the title).
let failed = false;
function fail(error) {
  failed = true;
  const line = text(error);
  show(line, true);
  if (testMode) document.title = `glossy: error: ${line}`;
}
window.addEventListener('error', (event) => fail(event.error || event.message));
window.addEventListener('unhandledrejection', (event) => fail(event.reason));

// One frame drawn: a canvas that skips (a hidden tab) is asked again, a few times.
async function drawFrame(app) {
  for (let attempt = 0; attempt < 100; attempt++) {
    const ms = await app.frame();
    if (ms !== null) return ms;
    await new Promise(requestAnimationFrame);
  }
  throw new Error('the canvas gave no texture to draw into');
}

// The model among files opened together: the .gltf or .glb (else the first, for the error).
function modelName(files) {
  const model = files.find(({ path }) => /\.(gltf|glb)$/i.test(path)) || files[0];
  return model ? model.path : 'nothing';
}

// Files from the file inputs or a drop, each { path, file }: a .gltf or .glb, and the .bin
// and images a .gltf names (several files, or a folder). An error is shown, and the scene stays.
async function loadFiles(app, files) {
  if (testMode) document.title = 'glossy: loading';
  const name = modelName(files);
  try {
    const contents = await Promise.all(files.map(async ({ file }) => new Uint8Array(await file.arrayBuffer())));
    const notes = app.loadFiles(files.map(({ path }) => path), contents);
    show(notes ? `loaded ${name}\n${notes}` : `loaded ${name}`, false);
    fillPanel(app);
  } catch (error) {
    show(`cannot load ${name}: ${text(error)}`, true);
  }
  if (testMode) {
    await drawFrame(app);
    result.textContent = await app.capture();
    if (!failed) document.title = 'glossy: done';
  }
}

// A dropped file or folder, recursively: { path, file } with the path under the drop.
async function entryFiles(entry, out) {
  if (entry.isFile) {
    const file = await new Promise((resolve, reject) => entry.file(resolve, reject));
    out.push({ path: entry.fullPath.replace(/^\//, ''), file });
  } else if (entry.isDirectory) {
    const reader = entry.createReader();
    for (;;) {
      const batch = await new Promise((resolve, reject) => reader.readEntries(resolve, reject));
      if (batch.length === 0) break;
      for (const child of batch) await entryFiles(child, out);
    }
  }
}

async function droppedFiles(transfer) {
  const entries = [...transfer.items].map((item) => item.webkitGetAsEntry && item.webkitGetAsEntry());
  if (entries.length === 0 || entries.some((entry) => !entry)) {
    return [...transfer.files].map((file) => ({ path: file.name, file }));
  }
  const out = [];
  for (const entry of entries) await entryFiles(entry, out);
  return out;
}

function fillPanel(app) {
  const views = panel.elements.view;
  views.replaceChildren(...app.views.map((name) => new Option(name, name)));
  for (const key of ['view', 'mode', 'model', 'roughness', 'planes', 'alpha', 'scale']) {
    const input = panel.elements[key];
    input.value = app.value(key);
    const output = input.parentElement.querySelector('output');
    if (output) output.textContent = input.value;
  }
  panel.className = app.value('model');
  document.getElementById('info').textContent =
    `${app.sceneName} on ${app.api} (${app.adapter}), ${app.clipMethod}, ` +
    `${app.reflectionFormat}${app.timestamps ? ', timestamps' : ''}`;
}

function setUpPanel(app) {
  panel.elements.mode.replaceChildren(...modeNames().map((name) => new Option(name, name)));
  fillPanel(app);
  panel.addEventListener('input', (event) => {
    const input = event.target;
    if (!input.name) return;
    try {
      app.set(input.name, input.value);
      const output = input.parentElement.querySelector('output');
      if (output) output.textContent = input.value;
      if (input.name === 'model') panel.className = input.value;
      show('', false);
    } catch (error) {
      show(text(error), true);
    }
  });
  panel.addEventListener('submit', (event) => event.preventDefault());
}

function setUpFiles(app) {
  for (const id of ['file', 'folder']) {
    const input = document.getElementById(id);
    input.addEventListener('change', () => {
      // A folder's files carry their path under it; single files only their name.
      const files = [...input.files].map((file) => ({ path: file.webkitRelativePath || file.name, file }));
      if (files.length > 0) loadFiles(app, files);
      input.value = '';
    });
  }
  window.addEventListener('dragover', (event) => {
    event.preventDefault();
    document.body.classList.add('dragging');
  });
  window.addEventListener('dragleave', () => document.body.classList.remove('dragging'));
  window.addEventListener('drop', (event) => {
    event.preventDefault();
    document.body.classList.remove('dragging');
    droppedFiles(event.dataTransfer).then((files) => {
      if (files.length > 0) loadFiles(app, files);
    }, (error) => show(`cannot read the dropped files: ${text(error)}`, true));
  });
}

// Orbit with the left button, look with the right (or shift), zoom with the wheel, fly with keys.
function setUpCamera(app) {
  let last = null;
  canvas.addEventListener('pointerdown', (event) => {
    canvas.setPointerCapture(event.pointerId);
    last = [event.clientX, event.clientY];
  });
  canvas.addEventListener('pointerup', () => (last = null));
  canvas.addEventListener('pointermove', (event) => {
    if (!last || event.buttons === 0) return;
    const [dx, dy] = [event.clientX - last[0], event.clientY - last[1]];
    last = [event.clientX, event.clientY];
    if (event.buttons & 2 || event.shiftKey) app.look(dx, dy);
    else app.orbit(dx, dy);
  });
  canvas.addEventListener('contextmenu', (event) => event.preventDefault());
  canvas.addEventListener('wheel', (event) => {
    event.preventDefault();
    app.zoom(-event.deltaY / 100);
  }, { passive: false });
  const held = new Set();
  window.addEventListener('keydown', (event) => {
    if (event.target instanceof HTMLInputElement || event.target instanceof HTMLSelectElement) return;
    if (event.key === 'r' || event.key === 'R') app.resetView();
    held.add(event.key.toLowerCase());
  });
  window.addEventListener('keyup', (event) => held.delete(event.key.toLowerCase()));
  window.addEventListener('blur', () => held.clear());
  const axis = (plus, minus) => (held.has(plus) ? 1 : 0) - (held.has(minus) ? 1 : 0);
  return (dtS) => {
    const [forward, right, up] = [axis('w', 's'), axis('d', 'a'), axis('e', 'q')];
    if (forward || right || up) app.fly(forward, right, up, dtS);
  };
}

async function interactive(app) {
  setUpPanel(app);
  setUpFiles(app);
  const fly = setUpCamera(app);
  const time = document.getElementById('time');
  let last = performance.now();
  let smoothed = null;
  let losses = 0;
  while (!failed) {
    await new Promise(requestAnimationFrame);
    const now = performance.now();
    fly((now - last) / 1000);
    last = now;
    const ms = await app.frame();
    // A lost device was recreated: say so (the wasm has kept the scene and settings).
    const notes = app.losses;
    if (notes.length > losses) {
      losses = notes.length;
      show(notes[notes.length - 1], false);
      fillPanel(app);
    }
    if (ms === null) continue;
    smoothed = smoothed === null ? ms : 0.9 * smoothed + 0.1 * ms;
    time.textContent = `frame ${smoothed.toFixed(1)} ms (recording to GPU done)`;
  }
}

async function test(app) {
  setUpFiles(app);
  const [width, height] = app.size;
  canvas.style.width = `${width}px`;
  canvas.style.height = `${height}px`;
  const frameMs = [];
  let firstFrameMs = null;
  for (let i = 0; i < app.frames; i++) {
    frameMs.push(await drawFrame(app));
    // performance.now() counts from the navigation's start: load to first frame.
    if (firstFrameMs === null) firstFrameMs = performance.now();
    // lose=N: the device is destroyed after frame N; the next frame must recover.
    if (app.loseAfter === i + 1) await app.loseDevice();
  }
  result.textContent = await app.capture();
  stats.textContent = JSON.stringify({
    api: app.api,
    adapter: app.adapter,
    clipMethod: app.clipMethod,
    reflectionFormat: app.reflectionFormat,
    timestamps: app.timestamps,
    width,
    height,
    loadToFirstFrameMs: firstFrameMs,
    frameMs,
    deviceLosses: app.losses,
  });
  if (!failed) document.title = 'glossy: done';
}

async function main() {
  await init();
  const app = await open(canvas, location.search);
  if (testMode) await test(app);
  else await interactive(app);
}

main().catch(fail);
