// The npm laz-perf (WebAssembly) decoder on the same LAZ files as bench_laz, for comparison:
//   node bench/lazperf.js <path to node_modules/laz-perf> <repeat> file.laz ...
// (install it anywhere: `npm install laz-perf` in a scratch folder). Prints one line per file:
// decoded points, wall and CPU seconds, M points/s; then, as bench_laz, the median and the
// fastest repeat's rate per core (each repeat timed on its own CPU time, process.cpuUsage: the
// same statistic as bench_laz's, which parses the line).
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
    const rates = [];
    for (let r = 0; r < repeat; ++r) {
      const rc = process.cpuUsage();
      const laszip = new lp.LASZip();
      laszip.open(filePtr, bytes.length);
      const n = laszip.getCount();
      const pointPtr = lp._malloc(laszip.getPointLength());
      for (let i = 0; i < n; ++i) laszip.getPoint(pointPtr);
      points += n;
      lp._free(pointPtr);
      laszip.delete();
      const rcu = process.cpuUsage(rc);
      const dc = (rcu.user + rcu.system) / 1e6;
      if (dc > 0) rates.push(n / dc / 1e6);
    }
    const wall = Number(process.hrtime.bigint() - w0) / 1e9;
    const c = process.cpuUsage(c0);
    const cpu = (c.user + c.system) / 1e6;
    lp._free(filePtr);
    console.log(`laz-perf  ${path.basename(file).padEnd(28)} ${String(points).padStart(10)} points  wall ${wall.toFixed(3).padStart(7)} s  cpu ${cpu.toFixed(3).padStart(7)} s  ${(points / wall / 1e6).toFixed(2).padStart(6)} M points/s (wall)  ${(points / cpu / 1e6).toFixed(2).padStart(6)} M points/s per core (cpu)`);
    rates.sort((a, b) => a - b);
    const h = rates.length >> 1;
    const median = rates.length === 0 ? 0 : rates.length % 2 ? rates[h] : 0.5 * (rates[h - 1] + rates[h]);
    const best = rates.length === 0 ? 0 : rates[rates.length - 1];
    console.log(`${''.padEnd(9)} ${''.padEnd(28)} per repeat, M points/s per core (cpu): median ${median.toFixed(2).padStart(6)}, best of ${rates.length} repeats (least disturbed) ${best.toFixed(2).padStart(6)}`);
  }
}
main().catch((e) => { console.error('lazperf.js:', e.message || e); process.exit(1); });
