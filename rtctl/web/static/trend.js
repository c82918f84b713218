// The rtctl dashboard's trend data: one Float64Array per column (t in s, then each signal as displayed),
// appended from the stream's binary blocks ({"rows": N, "f64": base64 of the columns' little-endian float64:
// rtctl/web/frames.py}) without a JS object per sample.  Loaded before dashboard.js;
// window.rtctlTrendData(signals) returns the store of that many signals.
"use strict";
window.rtctlTrendData = (signals) => {
  const MIN_ROWS = 1024;
  let n = 0;
  let columns = Array.from({length: 1 + signals}, () => new Float64Array(MIN_ROWS));
  // per signal: the scan time of its newest non-finite value (uPlot draws a gap at null only)
  let gapAt = new Array(signals).fill(-Infinity);

  function decode(block) {
    // the block's columns, as views of one buffer (the platform's byte order: little-endian everywhere)
    const bytes = Uint8Array.fromBase64 ? Uint8Array.fromBase64(block.f64)
      : Uint8Array.from(atob(block.f64), (c) => c.charCodeAt(0));
    const all = new Float64Array(bytes.buffer, 0, bytes.length / 8);
    return columns.map((_, c) => all.subarray(c * block.rows, (c + 1) * block.rows));
  }

  function firstAtOrAfter(value) {
    const t = columns[0];
    let low = 0, high = n;
    while (low < high) {
      const mid = (low + high) >> 1;
      if (t[mid] < value) low = mid + 1; else high = mid;
    }
    return low;
  }

  function reserve(k, oldest) {
    // room for k more rows: first drop the rows before scan time `oldest`, then grow (doubling)
    if (n + k <= columns[0].length) return;
    const drop = n ? firstAtOrAfter(oldest) : 0;
    const kept = n - drop;
    if (kept + k <= columns[0].length) {
      for (const column of columns) column.copyWithin(0, drop, n);
    } else {
      const size = Math.max(MIN_ROWS, 2 * (kept + k));
      columns = columns.map((column) => {
        const grown = new Float64Array(size);
        grown.set(column.subarray(drop, n));
        return grown;
      });
    }
    n = kept;
  }

  function add(block, span) {
    // the block's rows after the held ones; rows older than `span` s before its last may be dropped
    const k = block[0].length;
    if (!k) return;
    reserve(k, block[0][k - 1] - span);
    block.forEach((column, c) => columns[c].set(column, n));
    for (let i = 0; i < signals; i++) {
      const column = block[1 + i];
      for (let j = 0; j < k; j++) if (!Number.isFinite(column[j])) gapAt[i] = block[0][j];
    }
    n += k;
  }

  return {
    get length() { return n; },
    // the stream's first block (the history) replaces what is held; every later one is appended
    replace(block, span) { n = 0; gapAt = gapAt.map(() => -Infinity); add(decode(block), span); },
    append(block, span) { add(decode(block), span); },
    // the JSON history of /api/history ({"t": [...], "values": [[...] per signal]}, null for non-finite)
    replaceJson(samples, span) {
      n = 0;
      gapAt = gapAt.map(() => -Infinity);
      add([Float64Array.from(samples.t), ...samples.values.map((c) => Float64Array.from(c, (v) => (v === null ? NaN : v)))],
          span);
    },
    t: () => columns[0].subarray(0, n),
    column: (i) => columns[1 + i].subarray(0, n),
    lastT: () => columns[0][n - 1],
    // the newest value of signal i, null when none or not finite
    latest(i) { const v = columns[1 + i][n - 1]; return n && Number.isFinite(v) ? v : null; },
    // what the charts draw: the rows of the last `windowS` s (all when 0), as views (copies only with a gap)
    window(windowS) {
      const from = windowS > 0 ? firstAtOrAfter(columns[0][n - 1] - windowS) : 0;
      const x = columns[0].subarray(from, n);
      return {x, ys: gapAt.map((at, i) => {
        const y = columns[1 + i].subarray(from, n);
        return at >= x[0] ? Array.from(y, (v) => (Number.isFinite(v) ? v : null)) : y;
      })};
    },
  };
};
