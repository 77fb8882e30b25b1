// The npm laz-perf (WebAssembly) decoder on the same LAZ files as bench_laz, for comparison:
//   node bench/lazperf.js <path to node_modules/laz-perf> <repeat> file.laz ...
// (install it anywhere: `npm install laz-perf` in a scratch folder). Prints one line per file:
// decoded points, wall and CPU seconds, M points/s.
'use strict';
const fs = require('fs');
const path = require('path');

async function main() {
  const [mod, repeatArg, ...files] = process.argv.slice(2);
  const { createLazPerf } = require(path.resolve(mod));
  const lp = await createLazPerf();
  const repeat = Math.max(1, parseInt(repeatArg || '5', 10));
  for (const file of files) {
    const bytes = fs.readFileSync(file);
    const filePtr = lp._malloc(bytes.length);
    lp.HEAPU8.set(bytes, filePtr);
    const c0 = process.cpuUsage();
    const w0 = process.hrtime.bigint();
    let points = 0;
    for (let r = 0; r < repeat; ++r) {
      const laszip = new lp.LASZip();
      laszip.open(filePtr, bytes.length);
      const n = laszip.getCount();
      const pointPtr = lp._malloc(laszip.getPointLength());
      for (let i = 0; i < n; ++i) laszip.getPoint(pointPtr);
      points += n;
      lp._free(pointPtr);
      laszip.delete();
    }
    const wall = Number(process.hrtime.bigint() - w0) / 1e9;
    const c = process.cpuUsage(c0);
    const cpu = (c.user + c.system) / 1e6;
    lp._free(filePtr);
    console.log(`laz-perf  ${path.basename(file).padEnd(28)} ${String(points).padStart(10)} points  wall ${wall.toFixed(3).padStart(7)} s  cpu ${cpu.toFixed(3).padStart(7)} s  ${(points / wall / 1e6).toFixed(2).padStart(6)} M points/s (wall)  ${(points / cpu / 1e6).toFixed(2).padStart(6)} M points/s per core (cpu)`);
  }
}
main().catch((e) => { console.error('lazperf.js:', e.message || e); process.exit(1); });
