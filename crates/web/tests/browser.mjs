// The web app in a real headless Chromium (playwright-core driving the system's browser), run by
// scripts/web-test, which serves nothing itself: this file serves the built site on 127.0.0.1,
// opens each case's URL, and writes what it saw for scripts/web-test to judge with FLIP.
//
//   node browser.mjs --site DIR --out DIR --npm-prefix DIR [--chromium PATH] [--bench FRAMES]
//                    [--screenshot FILE.png]
//
// --npm-prefix is where `npm install --prefix` put playwright-core (ES modules ignore NODE_PATH).
//
// Cases (each in a fresh browser, since WebGPU on or off is a launch flag):
//   webgpu      the paper view at 640x512 on WebGPU (SwiftShader): must report api webgpu.
//   webgl2      the same with WebGPU disabled: the page must fall back to WebGL2 by itself.
//   bad-gltf    a broken .gltf given to the file input: the error is shown in the page, and the
//               next frame renders (its picture written for comparison with the one before).
//   good-gltf   a valid embedded .gltf: loaded, its notes shown, a different picture rendered.
//   three-file-gltf  a .gltf with its .bin and a green PNG texture as separate files, given to
//               the file input together: loaded, and the picture (judged by scripts/web-test)
//               shows the green textured panel.
//   folder-gltf  the same three files in a folder (the .bin and the PNG in subfolders), given to
//               the folder input: the paths under the folder resolve the URIs; drawn the same.
//   device-loss  WebGPU's device destroyed after the first frame (lose=1): the page recreates it,
//               says so once, and its last frame (judged by scripts/web-test) equals the frame of
//               a page that lost nothing.
//   modes-webgpu, modes-webgl2: every mode (and the paper model, and another view) at 160x128
//               renders one frame on each API (one browser each, a page per setting).
//   bench       (--bench N) N frames on WebGPU for the frame time (not a pass/fail check).
// --screenshot FILE writes the interactive page (panel and all, 1024x640) for the docs instead.
// Every case fails on a console error, an uncaught exception, or a title other than
// "glossy: done". Writes OUT/CASE.png, OUT/CASE-after.png, OUT/browser.json.
import { createRequire } from 'node:module';
import { createServer } from 'node:http';
import { deflateSync } from 'node:zlib';
import { readFile, writeFile, mkdir, rm } from 'node:fs/promises';
import { extname, join, normalize } from 'node:path';

function args() {
  const out = { chromium: '/usr/bin/chromium', bench: 0 };
  const argv = process.argv.slice(2);
  for (let i = 0; i < argv.length; i += 2) {
    const [key, value] = [argv[i], argv[i + 1]];
    if (value === undefined) throw new Error(`${key} needs a value`);
    if (key === '--site') out.site = value;
    else if (key === '--out') out.out = value;
    else if (key === '--chromium') out.chromium = value;
    else if (key === '--npm-prefix') out.npmPrefix = value;
    else if (key === '--bench') out.bench = Number(value);
    else if (key === '--screenshot') out.screenshot = value;
    else throw new Error(`unknown argument ${key}`);
  }
  if (!out.site || !out.out || !out.npmPrefix) {
    throw new Error('usage: browser.mjs --site DIR --out DIR --npm-prefix DIR');
  }
  return out;
}

const TYPES = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.wasm': 'application/wasm',
};

// A static server for the site folder: what `scripts/web --serve` does with python3.
function serve(site) {
  const server = createServer(async (request, response) => {
    const path = normalize(decodeURIComponent(new URL(request.url, 'http://x').pathname));
    const file = join(site, path.endsWith('/') ? `${path}index.html` : path);
    try {
      const body = await readFile(file);
      response.writeHead(200, { 'content-type': TYPES[extname(file)] || 'application/octet-stream' });
      response.end(body);
    } catch {
      response.writeHead(404);
      response.end();
    }
  });
  return new Promise((resolve) => server.listen(0, '127.0.0.1', () => resolve(server)));
}

// Chromium on SwiftShader: WebGPU (unsafe flags, as no GPU is on the machine) or none. WebGPU
// also needs the compositor on Vulkan (SwiftShader's): with ANGLE's GL the GPU process finds no
// shared-image backing for the WebGPU canvas and crashes at its first present ("A valid external
// Instance reference no longer exists"), even for a canvas that is only cleared.
const BASE_FLAGS = ['--headless=new', '--no-sandbox', '--enable-unsafe-swiftshader'];
const WEBGPU_FLAGS = [
  '--enable-unsafe-webgpu', '--use-webgpu-adapter=swiftshader',
  '--use-angle=vulkan', '--enable-features=Vulkan', '--use-vulkan=swiftshader',
];
const NO_WEBGPU_FLAGS = ['--use-angle=swiftshader', '--disable-features=WebGPU'];

async function launch(options, webgpu) {
  const { chromium } = createRequire(join(options.npmPrefix, 'package.json'))('playwright-core');
  return chromium.launch({
    executablePath: options.chromium,
    // Playwright's own `headless` means the old headless mode, which has no WebGPU.
    headless: false,
    args: [...BASE_FLAGS, ...(webgpu ? WEBGPU_FLAGS : NO_WEBGPU_FLAGS)],
  });
}

async function waitDone(page, timeoutMs) {
  await page.waitForFunction(
    () => document.title === 'glossy: done' || document.title.startsWith('glossy: error'),
    null,
    { timeout: timeoutMs, polling: 100 },
  );
  const title = await page.title();
  if (title !== 'glossy: done') throw new Error(`page says: ${title}`);
}

async function savePng(page, file) {
  const url = await page.textContent('#result');
  const prefix = 'data:image/png;base64,';
  if (!url || !url.startsWith(prefix)) throw new Error('no PNG data URL in <pre id="result">');
  await writeFile(file, Buffer.from(url.slice(prefix.length), 'base64'));
}

// A valid glTF with embedded data: one 4 m quad (the importer makes it the floor) and a
// coloured triangle standing on it.
function goodGltf() {
  const positions = new Float32Array([
    -2, 0, -2, 2, 0, -2, 2, 0, 2, -2, 0, 2, // quad
    -0.5, 0, 0, 0.5, 0, 0, 0, 1, 0, // triangle
  ]);
  const indices = new Uint16Array([0, 2, 1, 0, 3, 2, 4, 5, 6, 0]);
  const bin = Buffer.concat([Buffer.from(positions.buffer), Buffer.from(indices.buffer)]);
  return JSON.stringify({
    asset: { version: '2.0' },
    buffers: [{ byteLength: bin.length, uri: `data:application/octet-stream;base64,${bin.toString('base64')}` }],
    bufferViews: [
      { buffer: 0, byteOffset: 0, byteLength: positions.byteLength },
      { buffer: 0, byteOffset: positions.byteLength, byteLength: 18 },
    ],
    accessors: [
      { bufferView: 0, componentType: 5126, count: 7, type: 'VEC3', min: [-2, 0, -2], max: [2, 1, 2] },
      { bufferView: 1, componentType: 5123, count: 9, type: 'SCALAR' },
    ],
    materials: [{ pbrMetallicRoughness: { baseColorFactor: [0.9, 0.3, 0.1, 1], roughnessFactor: 0.3 } }],
    meshes: [{ primitives: [{ attributes: { POSITION: 0 }, indices: 1, material: 0 }] }],
    nodes: [{ mesh: 0 }],
    scenes: [{ nodes: [0] }],
    scene: 0,
  });
}

// A PNG of `width` x `height` pixels of one RGBA colour (node has zlib but no image encoder).
function solidPng(width, height, rgba) {
  const crcTable = Array.from({ length: 256 }, (_, n) => {
    let c = n;
    for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    return c >>> 0;
  });
  const crc32 = (bytes) => {
    let c = 0xffffffff;
    for (const b of bytes) c = crcTable[(c ^ b) & 0xff] ^ (c >>> 8);
    return (c ^ 0xffffffff) >>> 0;
  };
  const chunk = (type, data) => {
    const body = Buffer.concat([Buffer.from(type, 'ascii'), data]);
    const length = Buffer.alloc(4);
    length.writeUInt32BE(data.length);
    const crc = Buffer.alloc(4);
    crc.writeUInt32BE(crc32(body));
    return Buffer.concat([length, body, crc]);
  };
  const header = Buffer.alloc(13);
  header.writeUInt32BE(width, 0);
  header.writeUInt32BE(height, 4);
  header.set([8, 6, 0, 0, 0], 8); // 8-bit RGBA, no interlace
  const row = Buffer.concat([Buffer.from([0]), Buffer.from(Array(width).fill(rgba).flat())]);
  const pixels = Buffer.concat(Array(height).fill(row));
  return Buffer.concat([
    Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]),
    chunk('IHDR', header), chunk('IDAT', deflateSync(pixels)), chunk('IEND', Buffer.alloc(0)),
  ]);
}

// A .gltf in three files: a 4 m floor quad (grey) and a 1.6 m panel standing on it, textured
// with a separate green PNG; positions, UVs and indices in a separate .bin. The URIs are
// relative, the image's percent-encoded, as exporters write them.
function threeFileGltf(binUri = 'three.bin', pngUri = 'green%20panel.png') {
  const positions = new Float32Array([
    -2, 0, -2, 2, 0, -2, 2, 0, 2, -2, 0, 2, // floor
    -0.8, 0, 0, 0.8, 0, 0, 0.8, 1.6, 0, -0.8, 1.6, 0, // panel
  ]);
  const uvs = new Float32Array([0, 0, 1, 0, 1, 1, 0, 1, 0, 1, 1, 1, 1, 0, 0, 0]);
  // Each mesh's indices count from its own accessor's first vertex.
  const indices = new Uint16Array([0, 2, 1, 0, 3, 2, 0, 1, 2, 0, 2, 3]);
  const bin = Buffer.concat([Buffer.from(positions.buffer), Buffer.from(uvs.buffer), Buffer.from(indices.buffer)]);
  const json = JSON.stringify({
    asset: { version: '2.0' },
    buffers: [{ byteLength: bin.length, uri: binUri }],
    bufferViews: [
      { buffer: 0, byteOffset: 0, byteLength: positions.byteLength },
      { buffer: 0, byteOffset: positions.byteLength, byteLength: uvs.byteLength },
      { buffer: 0, byteOffset: positions.byteLength + uvs.byteLength, byteLength: indices.byteLength },
    ],
    accessors: [
      { bufferView: 0, componentType: 5126, count: 4, type: 'VEC3', min: [-2, 0, -2], max: [2, 0, 2] },
      { bufferView: 0, byteOffset: 48, componentType: 5126, count: 4, type: 'VEC3', min: [-0.8, 0, 0], max: [0.8, 1.6, 0] },
      { bufferView: 1, componentType: 5126, count: 4, type: 'VEC2' },
      { bufferView: 1, byteOffset: 32, componentType: 5126, count: 4, type: 'VEC2' },
      { bufferView: 2, componentType: 5123, count: 6, type: 'SCALAR' },
      { bufferView: 2, byteOffset: 12, componentType: 5123, count: 6, type: 'SCALAR' },
    ],
    images: [{ uri: pngUri }],
    textures: [{ source: 0 }],
    materials: [
      { pbrMetallicRoughness: { baseColorFactor: [0.5, 0.5, 0.5, 1], roughnessFactor: 0.3 } },
      { pbrMetallicRoughness: { baseColorTexture: { index: 0 }, metallicFactor: 0, roughnessFactor: 0.8 }, doubleSided: true },
    ],
    meshes: [
      { primitives: [{ attributes: { POSITION: 0, TEXCOORD_0: 2 }, indices: 4, material: 0 }] },
      { primitives: [{ attributes: { POSITION: 1, TEXCOORD_0: 3 }, indices: 5, material: 1 }] },
    ],
    nodes: [{ mesh: 0 }, { mesh: 1 }],
    scenes: [{ nodes: [0, 1] }],
    scene: 0,
  });
  return [
    { name: 'three.gltf', mimeType: 'model/gltf+json', buffer: Buffer.from(json) },
    { name: 'three.bin', mimeType: 'application/octet-stream', buffer: bin },
    { name: 'green panel.png', mimeType: 'image/png', buffer: solidPng(4, 4, [20, 220, 40, 255]) },
  ];
}

// threeFileGltf's files as a folder on disk, `Model/` with the .bin and the image in subfolders
// (the folder input takes a folder, not buffers); returns the folder.
async function gltfFolder(out) {
  const folder = join(out, 'folder-gltf', 'Model');
  await rm(join(out, 'folder-gltf'), { recursive: true, force: true });
  const [gltf, bin, png] = threeFileGltf('buffers/three.bin', './textures/green%20panel.png');
  for (const [path, file] of [['three.gltf', gltf], ['buffers/three.bin', bin], ['textures/green panel.png', png]]) {
    await mkdir(join(folder, path, '..'), { recursive: true });
    await writeFile(join(folder, path), file.buffer);
  }
  return folder;
}

async function runCase(options, origin, spec) {
  const browser = await launch(options, spec.webgpu);
  const problems = [];
  const warnings = [];
  try {
    const page = await browser.newPage({ viewport: spec.viewport });
    page.on('console', (message) => {
      const line = `${message.type()}: ${message.text()}`;
      if (message.type() === 'error') problems.push(`console ${line}`);
      else if (message.type() === 'warning') warnings.push(line);
    });
    page.on('pageerror', (error) => problems.push(`uncaught: ${error.message}`));
    const started = Date.now();
    await page.goto(`${origin}/?${spec.query}`);
    await waitDone(page, spec.timeoutMs);
    const wallMs = Date.now() - started;
    await savePng(page, join(options.out, `${spec.name}.png`));
    const stats = JSON.parse(await page.textContent('#stats'));
    const report = { name: spec.name, query: spec.query, wallMs, stats, warnings, problems };
    if (spec.expectApi && stats.api !== spec.expectApi) {
      problems.push(`rendered with ${stats.api}, expected ${spec.expectApi}`);
    }
    // One note per expected loss, each matching its pattern; none elsewhere.
    const expected = spec.expectLosses || [];
    const notes = stats.deviceLosses || [];
    if (notes.length !== expected.length || !expected.every((pattern, i) => pattern.test(notes[i]))) {
      problems.push(`device losses ${JSON.stringify(notes)}, expected ${expected.map(String).join(', ') || 'none'}`);
    }
    if (spec.file || spec.folder) {
      const files = spec.folder ? [] : [spec.file].flat();
      const fileName = spec.folder ? spec.modelPath : files[0].name;
      if (spec.folder) await page.setInputFiles('#folder', await gltfFolder(options.out));
      else await page.setInputFiles('#file', files);
      await page.waitForFunction(
        () => document.getElementById('message').textContent !== '' && document.title !== 'glossy: loading',
        null,
        { timeout: spec.timeoutMs, polling: 100 },
      );
      await waitDone(page, spec.timeoutMs);
      report.message = await page.textContent('#message');
      report.messageIsError = await page.$eval('#message', (e) => e.classList.contains('error'));
      await savePng(page, join(options.out, `${spec.name}-after.png`));
      const ok = spec.expectError
        ? report.messageIsError && report.message.includes(fileName)
        : !report.messageIsError && report.message.startsWith(`loaded ${fileName}`);
      if (!ok) problems.push(`unexpected message after loading ${fileName}: ${report.message}`);
    }
    return report;
  } catch (error) {
    problems.push(String(error.message || error));
    return { name: spec.name, query: spec.query, warnings, problems };
  } finally {
    await browser.close();
  }
}

// Every mode of the panel, the paper model and another view: each must finish with a clean console.
const MODE_QUERIES = [
  'mode=none', 'mode=mirror', 'mode=glossy&model=paper', 'mode=glossy&model=paper&planes=128',
  'mode=mirror-fresnel', 'mode=gauss-fullres', 'mode=kawase-depth', 'mode=accum-16',
  'view=overview&roughness=0.2',
];

async function runModes(options, origin, name, webgpu, timeoutMs) {
  const browser = await launch(options, webgpu);
  const problems = [];
  try {
    for (const query of MODE_QUERIES) {
      const page = await browser.newPage();
      page.on('console', (message) => {
        if (message.type() === 'error') problems.push(`${query}: console error: ${message.text()}`);
      });
      page.on('pageerror', (error) => problems.push(`${query}: uncaught: ${error.message}`));
      try {
        await page.goto(`${origin}/?size=160x128&frames=1&${query}`);
        await waitDone(page, timeoutMs);
        const stats = JSON.parse(await page.textContent('#stats'));
        const api = webgpu ? 'webgpu' : 'webgl2';
        if (stats.api !== api) problems.push(`${query}: rendered with ${stats.api}, expected ${api}`);
      } catch (error) {
        problems.push(`${query}: ${error.message || error}`);
      }
      await page.close();
    }
  } finally {
    await browser.close();
  }
  return { name, queries: MODE_QUERIES, warnings: [], problems };
}

async function main() {
  const options = args();
  await mkdir(options.out, { recursive: true });
  const server = await serve(options.site);
  const origin = `http://127.0.0.1:${server.address().port}`;
  const paper = 'view=paper&mode=glossy&size=640x512&frames=3';
  const small = 'view=paper&mode=glossy&size=320x256&frames=1';
  const timeoutMs = 180_000;
  const cases = [
    { name: 'webgpu', query: paper, webgpu: true, expectApi: 'webgpu', timeoutMs },
    { name: 'webgl2', query: paper, webgpu: false, expectApi: 'webgl2', timeoutMs },
    {
      name: 'bad-gltf', query: small, webgpu: true, timeoutMs, expectError: true,
      file: { name: 'bad.gltf', mimeType: 'model/gltf+json', buffer: Buffer.from('{"asset": {"version": "2.0"}, "meshes": [') },
    },
    {
      name: 'good-gltf', query: small, webgpu: true, timeoutMs, expectError: false,
      file: { name: 'good.gltf', mimeType: 'model/gltf+json', buffer: Buffer.from(goodGltf()) },
    },
    { name: 'three-file-gltf', query: small, webgpu: true, timeoutMs, expectError: false, file: threeFileGltf() },
    {
      name: 'folder-gltf', query: small, webgpu: true, timeoutMs, expectError: false, folder: true,
      modelPath: 'Model/three.gltf',
    },
    {
      name: 'device-loss', query: 'view=paper&mode=glossy&size=320x256&frames=3&lose=1', webgpu: true,
      expectApi: 'webgpu', timeoutMs, expectLosses: [/^device lost at frame 1 \(destroyed\b.*\), recreated$/],
    },
  ];
  if (options.bench > 0) {
    cases.push({ name: 'bench', query: `view=paper&mode=glossy&size=640x512&frames=${options.bench}`, webgpu: true, expectApi: 'webgpu', timeoutMs: 600_000 });
  }
  if (options.screenshot) {
    const browser = await launch(options, true);
    const page = await browser.newPage({ viewport: { width: 1024, height: 640 } });
    await page.goto(`${origin}/?view=paper`);
    // The frame time shows once frames are being drawn; a few more let it settle.
    await page.waitForFunction(() => document.getElementById('time').textContent !== '', null, { timeout: 300_000 });
    await page.waitForTimeout(3000);
    await page.screenshot({ path: options.screenshot });
    await browser.close();
    server.close();
    return;
  }
  const reports = [];
  for (const spec of cases) {
    const report = await runCase(options, origin, spec);
    const verdict = report.problems.length === 0 ? 'ok' : `FAILED: ${report.problems.join('; ')}`;
    console.log(`browser: ${spec.name}: ${verdict}`);
    reports.push(report);
  }
  for (const [name, webgpu] of [['modes-webgpu', true], ['modes-webgl2', false]]) {
    const report = await runModes(options, origin, name, webgpu, timeoutMs);
    const verdict = report.problems.length === 0 ? 'ok' : `FAILED: ${report.problems.join('; ')}`;
    console.log(`browser: ${name}: ${verdict}`);
    reports.push(report);
  }
  server.close();
  await writeFile(join(options.out, 'browser.json'), `${JSON.stringify(reports, null, 2)}\n`);
  process.exit(reports.every((r) => r.problems.length === 0) ? 0 : 1);
}

main().catch((error) => {
  console.error(`error: ${error.message || error}`);
  process.exit(1);
});
