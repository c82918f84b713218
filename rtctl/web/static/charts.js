// The rtctl dashboard's charts (uPlot): one trend per signal, Pause and zoom, the CSV links, and the
// wake-up latency histogram.  The trend data is static/trend.js's store (state.trend).
// Drawing cost (the page's main thread, Chromium without a GPU): the canvases have a fixed size, set
// at build and on a window resize only (no layout read while drawing); a trend line is 1 px wide (Skia
// draws it as a hairline, a thicker one is stroked as a polygon); uPlot itself keeps at most one
// min/max pair per pixel column of a line.
"use strict";
(() => {
  const R = window.rtctl;
  const {$, state, fmt, element, signalId, shownValue} = R;
  const COLORS = ["#2f5fd0", "#c62828", "#1a7f37", "#b26a00", "#7b3fb5", "#00838f", "#6d4c41", "#546e7a"];

  function chartWidth() {
    return Math.max(320, $("charts").clientWidth - 8);
  }

  function buildCharts(signals) {
    const host = $("charts");
    host.textContent = "";
    state.trend = window.rtctlTrendData(signals.length);
    const width = chartWidth(), height = signals.length > 4 ? 110 : 150;
    state.charts = signals.map((signal, i) => {
      const box = element("div", {class: "chart", id: `chart-${signalId(signal)}`});
      const unit = signal.names.length ? "" : ` [${signal.unit}]`;
      const head = element("div", {class: "chart-head"},
        element("span", {class: "label", id: `label-${signalId(signal)}`}, `${signal.label}${unit}`,
          element("span", {class: "source"}, `  ${signal.source}`)),
        element("span", {class: "value", id: `value-${signalId(signal)}`}, "–"));
      const yValues = signal.names.length
        ? (u, ticks) => ticks.map((v) => (Number.isInteger(v) ? shownValue(signal, v) : ""))
        : (u, ticks) => ticks.map((v) => fmt(v, 4));
      box.append(head);
      host.append(box);
      const plot = new uPlot({
        width, height,
        scales: {x: {time: false}},
        legend: {show: false},
        cursor: {drag: {x: true, y: false, setScale: false}, sync: {key: "rtctl"}},
        series: [{label: "t"}, {label: signal.name, stroke: COLORS[i % COLORS.length], width: 1,
                                spanGaps: false, points: {show: false}}],
        axes: [{size: 28, values: (u, ticks) => ticks.map((v) => `${fmt(v, 4)} s`)},
               {size: 72, values: yValues, label: signal.names.length ? "" : signal.unit, labelSize: 14}],
        hooks: {setSelect: [zoomed]},
      }, [[], []], box);
      plot.over.addEventListener("dblclick", () => setPaused(false));
      return plot;
    });
    window.addEventListener("resize", () => {
      const resized = chartWidth();
      for (const chart of state.charts) chart.setSize({width: resized, height: chart.height});
    });
  }

  function zoomed(u) {
    if (u.select.width < 2) return;
    const min = u.posToVal(u.select.left, "x");
    const max = u.posToVal(u.select.left + u.select.width, "x");
    setPaused(true);
    for (const chart of state.charts) chart.setScale("x", {min, max});
    u.setSelect({left: 0, top: 0, width: 0, height: 0}, false);
  }

  function setPaused(paused) {
    state.paused = paused;
    $("pause").textContent = paused ? "Resume" : "Pause";
    $("charts").classList.toggle("paused", paused);
    if (!paused) drawTrends();
  }

  // the times of the last trend redraws (performance.now(), ms) and the data held, for
  // benchmarks/bench_web_frames.py and tests/web/test_frames.py
  const drawn = [];
  window.rtctlTrend = {frames: drawn, t: () => state.trend.t(), column: (i) => state.trend.column(i)};

  function drawTrends() {
    // the charts, from the data held (not while paused: the zoomed range stays)
    const trend = state.trend;
    if (!trend.length || state.paused) return;
    const {x, ys} = trend.window(state.windowS);
    state.charts.forEach((chart, i) => chart.setData([x, ys[i]]));
    drawn.push(performance.now());
    if (drawn.length > 2000) drawn.splice(0, 1000);
  }

  function showValues() {
    // the newest value of each signal beside its chart's label
    const trend = state.trend;
    if (!trend.length) return;
    state.session.signals.forEach((signal, i) => R.text(`value-${signalId(signal)}`, shownValue(signal, trend.latest(i))));
  }

  function download(query) {
    const link = element("a", {href: `/api/trend.csv${query}`, download: ""});
    document.body.append(link);
    link.click();
    link.remove();
  }

  function visibleWindow() {
    // the x range the charts show: the zoomed or paused range, else the live window
    const scale = state.charts.length ? state.charts[0].scales.x : null;
    if (scale && scale.min !== null && scale.max !== null && scale.min !== undefined) {
      return `?from=${scale.min}&to=${scale.max}`;
    }
    const last = state.trend.lastT();
    return state.trend.length ? `?from=${last - state.windowS}&to=${last}` : "";
  }

  function buildHistogram() {
    const host = $("histogram");
    state.histogram = new uPlot({
      width: Math.max(300, host.clientWidth - 4), height: 150,
      legend: {show: false},
      cursor: {show: false},
      scales: {x: {time: false}, y: {distr: 3}},
      series: [{}, {label: "cycles", fill: "#2f5fd055", stroke: "#2f5fd0",
                    paths: uPlot.paths.bars({size: [0.9, 40]})}],
      axes: [{size: 30, values: (u, ticks) => ticks.map((i) => {
        const edges = state.edges || [];
        return Number.isInteger(i) && edges[i] !== undefined ? fmt(edges[i], 2) : "";
      })}, {size: 64}],
    }, [[], []], host);
  }

  function drawHistogram(latency) {
    // recomputed twice a second (hub.LATENCY_INTERVAL): redrawn only when its count of cycles changed
    if (!latency || !latency.counts || !latency.count || latency.count === state.histogramCount) return;
    state.histogramCount = latency.count;
    const first = latency.counts.findIndex((c) => c > 0);
    let last = latency.counts.length - 1;
    while (last > first && latency.counts[last] === 0) last--;
    state.edges = latency.edges;
    const x = [], y = [];
    for (let i = Math.max(0, first - 1); i <= Math.min(latency.counts.length - 1, last + 1); i++) {
      x.push(i);
      y.push(latency.counts[i] > 0 ? latency.counts[i] : null);
    }
    state.histogram.setData([x, y]);
  }

  R.charts = {buildCharts, setPaused, drawTrends, showValues, download, visibleWindow, buildHistogram, drawHistogram};
})();
