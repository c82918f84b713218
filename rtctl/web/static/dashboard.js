// The rtctl dashboard page: live trends (uPlot), scan statistics, online parameters, stop.
// Everything comes from this page's own origin: /api/session, /api/history, /api/events (SSE).
// Updates are applied as they arrive (the trend rows appended, static/trend.js); what they change is
// drawn on the next animation frame, at most once a frame.
"use strict";
(() => {
  const $ = (id) => document.getElementById(id);
  const COLORS = ["#2f5fd0", "#c62828", "#1a7f37", "#b26a00", "#7b3fb5", "#00838f", "#6d4c41", "#546e7a"];
  const state = {
    session: null, charts: [], histogram: null, trend: null, paused: false, windowS: 10,
    historyS: 120, ended: false, messages: [], events: null, writable: false, latest: null,
    lastUpdate: 0, stale: false, leaving: false, auditShown: null, histogramCount: null,
  };
  // no update for this long (and at least 3 refresh intervals): the page says "no data", never "active"
  const STALE_MS = 700;

  function fmt(v, digits = 5) {
    if (v === null || v === undefined || Number.isNaN(v)) return "–";
    if (v === 0) return "0";
    const a = Math.abs(v);
    if (a >= 1e5 || a < 1e-3) return v.toExponential(3);
    return Number(v.toPrecision(digits)).toString();
  }
  const us = (ns) => (ns === null || ns === undefined ? null : ns / 1e3);
  // element ids of a trend signal: its kind and name (an output and a trace may share a name)
  const signalId = (signal) => `${signal.kind}-${signal.name}`;

  function shownValue(signal, v) {
    // a code signal (region, mode) by its name from the profile's status: entry, else the number
    if (!signal.names.length || v === null || v === undefined || Number.isNaN(v)) return fmt(v);
    const code = Math.round(v);
    return code >= 0 && code < signal.names.length ? signal.names[code] : fmt(v);
  }

  function element(tag, attrs = {}, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) {
      if (k === "class") e.className = v; else e.setAttribute(k, v);
    }
    for (const c of children) e.append(c);
    return e;
  }

  // -- trends ---------------------------------------------------------------------------
  function chartWidth() {
    return Math.max(320, $("charts").clientWidth - 8);
  }

  function buildCharts(signals) {
    const host = $("charts");
    host.textContent = "";
    state.trend = window.rtctlTrendData(signals.length);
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
        width: chartWidth(), height: signals.length > 4 ? 110 : 150,
        scales: {x: {time: false}},
        legend: {show: false},
        cursor: {drag: {x: true, y: false, setScale: false}, sync: {key: "rtctl"}},
        series: [{label: "t"}, {label: signal.name, stroke: COLORS[i % COLORS.length], width: 1.5,
                                spanGaps: false}],
        axes: [{size: 28, values: (u, ticks) => ticks.map((v) => `${fmt(v, 4)} s`)},
               {size: 72, values: yValues, label: signal.names.length ? "" : signal.unit, labelSize: 14}],
        hooks: {setSelect: [zoomed]},
      }, [[], []], box);
      plot.over.addEventListener("dblclick", () => setPaused(false));
      return plot;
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

  // the rows kept: the history, and while paused every row since (the zoomed range stays)
  const span = () => (state.paused ? Infinity : state.historyS);

  // the times of the last trend redraws (performance.now(), ms) and the data held, for
  // benchmarks/bench_web_frames.py and tests/web/test_frames.py
  const drawn = [];
  window.rtctlTrend = {frames: drawn, t: () => state.trend.t(), column: (i) => state.trend.column(i)};

  function drawTrends() {
    const trend = state.trend;
    if (!trend.length) return;
    state.session.signals.forEach((signal, i) => {
      $(`value-${signalId(signal)}`).textContent = shownValue(signal, trend.latest(i));
    });
    if (state.paused) return;
    const {x, ys} = trend.window(state.windowS);
    state.charts.forEach((chart, i) => chart.setData([x, ys[i]]));
    drawn.push(performance.now());
    if (drawn.length > 2000) drawn.splice(0, 1000);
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

  // -- latency histogram ----------------------------------------------------------------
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

  // -- status -----------------------------------------------------------------------------
  function buildTables(outputs) {
    const table = $("stats");
    const head = element("tr", {});
    for (const label of ["µs", "median", "p99", "p99.9", "max"]) head.append(element("th", {}, label));
    table.append(head);
    for (const [label, key, columns] of [["wake-up latency", "latency", ["median", "p99", "p999", "max"]],
                                         ["cycle time (mean)", "cycle", ["median", null, null, "max"]],
                                         ["program (mean)", "program", ["median", null, null, "max"]]]) {
      const row = element("tr", {}, element("td", {}, label));
      for (const column of columns) {
        row.append(column ? element("td", {id: `stat-${key}-${column}`}, "–") : element("td", {}, ""));
      }
      table.append(row);
    }
    for (const [label, id] of [["cycles", "stat-cycles"], ["overruns (runtime / host)", "stat-overruns"],
                               ["missed slots", "stat-missed"], ["bad I/O cycles", "stat-io"],
                               ["cycles in the histogram", "stat-received"], ["feed rows dropped", "stat-lost"]]) {
      table.append(element("tr", {}, element("td", {}, label), element("td", {colspan: "4", id}, "–")));
    }
    const list = $("outputs");
    for (const name of outputs) {
      list.append(element("tr", {}, element("td", {}, name), element("td", {id: `output-${name}`}, "–")));
    }
    const note = element("td", {colspan: "2", class: "empty", id: "outputs-note"},
                         "the safe outputs, written once at the stop");
    note.hidden = true;
    list.append(element("tr", {}, note));
  }

  function showStatus(status, latency) {
    if (!status) return;
    state.latest = status;
    const badge = $("state");
    badge.textContent = status.state;
    badge.className = `state ${status.state}`;
    const reason = $("reason");
    reason.className = status.state === "fault" ? "reason fault" : "reason";
    reason.textContent = status.state === "fault" ? `fault: ${status.fault}`
      : status.state === "stopped" ? `stopped: ${status.stop}`
      : state.notice && performance.now() < state.notice.until ? state.notice.text : "";
    $("cycle").textContent = status.cycle.toLocaleString("en");
    $("time").textContent = `${status.t.toFixed(3)} s`;
    setControls(status.state === "active");

    const h = status.histograms, c = status.counters;
    const cells = {
      "stat-latency-median": us(latency && latency.p50), "stat-latency-p99": us(latency && latency.p99),
      "stat-latency-p999": us(latency && latency["p99.9"]), "stat-latency-max": us(h.latency.max),
      "stat-cycle-median": us(h.cycle.mean), "stat-cycle-max": us(h.cycle.max),
      "stat-program-median": us(h.program.mean), "stat-program-max": us(h.program.max),
    };
    for (const [id, value] of Object.entries(cells)) $(id).textContent = fmt(value, 4);
    const counters = {
      "stat-cycles": c.cycles, "stat-overruns": `${c.overruns} (${c.overruns_runtime} / ${c.overruns_host})`,
      "stat-missed": c.missed_slots, "stat-io": c.io_bad_cycles, "stat-received": latency ? latency.count : 0,
      "stat-lost": status.lost,
    };
    for (const [id, value] of Object.entries(counters)) $(id).textContent = String(value);
    for (const [name, value] of Object.entries(status.params)) {
      const cell = $(`param-value-${name}`);
      if (cell) cell.textContent = fmt(value, 6);
      const raw = $(`param-raw-${name}`);
      const p = state.paramsByName[name];
      if (raw && p) raw.textContent = `raw ${Math.round((value - p.offset) / p.scale)}`;
      // an edit starts from the current value: the field follows it until the operator touches it
      const input = $(`param-input-${name}`);
      if (input && input.dataset.edited !== "1" && document.activeElement !== input) input.value = fmt(value, 10);
    }
    for (const [name, value] of Object.entries(status.outputs)) $(`output-${name}`).textContent = fmt(value, 6);
    $("outputs-note").hidden = status.state === "active" || status.state === "configured";
    drawHistogram(latency);
  }

  function showAudit(entries) {
    const text = JSON.stringify(entries);
    if (text === state.auditShown) return;
    state.auditShown = text;
    const list = $("audit");
    list.textContent = "";
    if (!entries.length) {
      list.append(element("li", {class: "empty"}, "none yet"));
      return;
    }
    for (const entry of entries.slice().reverse()) {
      const when = new Date(entry.wall * 1000).toLocaleTimeString("en-GB");
      list.append(element("li", {class: entry.ok ? "ok" : "refused"}, `${when} ${entry.client}: ${entry.text}`));
    }
  }

  // -- parameters and stop -------------------------------------------------------------------
  function buildParams(params) {
    const host = $("params");
    host.textContent = "";
    state.paramsByName = Object.fromEntries(params.map((p) => [p.name, p]));
    if (!params.length) {
      host.append(element("div", {class: "empty"},
        "no online parameters: the profile's hmi section names no writable param: entry"));
      return;
    }
    const groups = new Map();
    for (const p of params) {
      // element ids: a group's are group-*, a single parameter's param-*: never the same by construction
      const key = p.group ? `group-${p.group}` : `param-${p.name}`;
      if (!groups.has(key)) groups.set(key, []);
      groups.get(key).push(p);
    }
    for (const [key, members] of groups) {
      const box = element("div", {class: "param-group"});
      for (const p of members) {
        const range = [p.minimum, p.maximum].some((v) => v !== null)
          ? ` ${p.minimum === null ? "" : fmt(p.minimum)}..${p.maximum === null ? "" : fmt(p.maximum)}` : "";
        const check = p.check !== "none" ? ` ${p.check}` : "";
        const integer = ["int16", "uint16", "int32", "uint32"].includes(p.type);
        const word = integer ? ` ${p.type} word, steps of ${fmt(p.scale)}` : ` ${p.type}`;
        const input = element("input", {id: `param-input-${p.name}`, type: "text", inputmode: "decimal",
                                        "aria-label": `new value of ${p.name} in ${p.unit}`});
        for (const event of ["focus", "input", "change"]) {
          input.addEventListener(event, () => { input.dataset.edited = "1"; });
        }
        box.append(element("div", {class: "param"},
          element("span", {class: "name"}, p.name,
            element("span", {class: "range"}, ` [${p.unit}]${range}${check}`),
            element("span", {class: "word"}, word)),
          element("span", {class: "current", id: `param-value-${p.name}`}, "–"),
          element("span", {class: "raw", id: `param-raw-${p.name}`}, ""),
          input));
      }
      const apply = element("button", {id: `${key.startsWith("group-") ? "group" : "param"}-apply-${key.slice(6)}`},
        members.length > 1 ? `Apply group ${members[0].group}` : "Apply");
      const result = element("span", {class: "result",
                                      id: `${key.startsWith("group-") ? "group" : "param"}-result-${key.slice(6)}`});
      apply.addEventListener("click", () => applyGroup(key, members, result));
      apply.disabled = !state.writable;
      box.append(element("div", {class: "param-actions"}, apply, result));
      host.append(box);
    }
  }

  function setControls(active) {
    // Stop and Apply only while the run is active, its updates are fresh, and the page may write
    const enabled = state.writable && active && !state.ended && !state.stale && !state.leaving;
    $("stop").disabled = !enabled;
    for (const button of document.querySelectorAll(".param-actions button")) button.disabled = !enabled;
  }

  async function post(path, body) {
    const headers = {"Content-Type": "application/json", "X-Rtctl-Session": state.session.session};
    const token = $("token").value.trim();
    if (token) headers.Authorization = `Bearer ${token}`;
    let response;
    try {
      response = await fetch(path, {method: "POST", headers, body: JSON.stringify(body), cache: "no-store",
                                    credentials: "same-origin"});
    } catch (error) {
      return {refused: `no answer from the dashboard (${error.message})`};
    }
    const text = await response.text();
    try { return JSON.parse(text); } catch (error) { return {refused: text.trim() || response.statusText}; }
  }

  async function applyGroup(key, members, result) {
    const values = {};
    for (const p of members) {
      const text = $(`param-input-${p.name}`).value.trim();
      const value = Number(text);
      if (text === "" || !Number.isFinite(value)) {
        result.className = "result refused";
        result.textContent = `enter a number for ${p.name}`;
        return;
      }
      values[p.name] = value;
    }
    result.className = "result";
    result.textContent = "…";
    const answer = await post("/api/params", {values});
    if (answer.refused) {
      result.className = "result refused";
      result.textContent = `refused: ${answer.refused}`;
    } else {
      result.className = "result ok";
      for (const p of members) delete $(`param-input-${p.name}`).dataset.edited;    // follow the new value
      result.textContent = `applied at cycle ${answer.cycle}: ` + answer.changes.map(
        ([name, value], i) => `${name} ${fmt(answer.before[i], 6)} → ${fmt(value, 6)}`).join(", ");
    }
  }

  async function stop() {
    $("stop").disabled = true;
    const answer = await post("/api/stop", {});
    if (answer.refused) {
      // kept up for 10 s (the next updates would otherwise clear it at once)
      state.notice = {text: `stop refused: ${answer.refused}`, until: performance.now() + 10000};
      $("reason").textContent = state.notice.text;
    } else if (state.latest && state.latest.state === "active") {
      $("reason").textContent = "stop requested…";      // until the run's final status arrives
    }
  }

  // -- the stream -------------------------------------------------------------------------------
  function onUpdate(message) {
    if (message.run && message.run !== state.session.run) { otherRun(message.run); return; }
    const now = performance.now();
    state.lastUpdate = now;
    if (state.stale) {
      state.stale = false;
      document.body.classList.remove("stale");
    }
    state.messages.push(now);
    while (state.messages.length && state.messages[0] < now - 2000) state.messages.shift();
    $("rate").textContent = `${(state.messages.length / 2).toFixed(0)} updates/s`;
    if (message.samples) state.trend.append(message.samples, span());
    // the newest of each, shown on the next frame (events come only when they changed: kept until shown)
    Object.assign(shown, {status: message.status, latency: message.latency, audit: message.audit || shown.audit,
                          events: message.events || shown.events, trend: shown.trend || Boolean(message.samples)});
    if (message.type !== "end") { scheduleDraw(); return; }
    draw();
    state.ended = true;
    if (state.events) state.events.close();
    $("rate").textContent = "run ended";
    setControls(false);
    showVerdict(message.status, message.gone);
  }

  function showVerdict(status, gone) {
    const verdict = $("verdict");
    verdict.hidden = false;
    if (gone) {
      $("state").textContent = "runtime gone";
      $("state").className = "state gone";
      verdict.textContent = gone;
      return;
    }
    if (!status) { verdict.textContent = "the run ended before its first status"; return; }
    const why = status.state === "fault" ? `fault: ${status.fault}` : status.stop ? status.stop : status.state;
    verdict.textContent = `run ${state.session.run} ended ${status.state} at cycle ${status.cycle} ` +
      `(t = ${status.t.toFixed(3)} s, ${status.counters.overruns} overruns): ${why}. ` +
      "Final values below; the page is read-only.";
  }

  function watchFreshness() {
    // the age of the last update, and "no data" when the feed stops (web process or runtime gone)
    const age = performance.now() - state.lastUpdate;
    const label = $("age");
    if (state.ended) {
      label.textContent = "final state";
      label.className = "age";
      return;
    }
    label.textContent = state.lastUpdate ? `updated ${(age / 1000).toFixed(1)} s ago` : "no update yet";
    const limit = Math.max(STALE_MS, 3000 * state.session.refresh);
    if (age > limit && !state.stale && !state.leaving) {
      state.stale = true;
      document.body.classList.add("stale");
      $("state").textContent = "no data";
      $("state").className = "state stale";
      $("reason").className = "reason fault";
      $("reason").textContent = "no update from the runtime: it or its dashboard is gone; " +
        "the values shown are the last received, not live";
      $("rate").textContent = "no data";
      setControls(false);
    }
    label.className = state.stale ? "age stale" : "age";
  }

  function otherRun(run) {
    // this address now serves another run: never mix its data into this page's; load it afresh
    if (state.leaving) return;
    state.leaving = true;
    if (state.events) state.events.close();
    setControls(false);
    $("state").textContent = "another run";
    $("state").className = "state stale";
    $("reason").textContent = `this address now serves run ${run} (this page showed ${state.session.run}): reloading`;
    setTimeout(() => window.location.reload(), 1000);
  }

  // the alarms and events list (static/alarms.js), drawn with this page's helpers
  const alarms = window.rtctlAlarms({$, element, post, writable: () => state.writable, showAudit});
  const showEvents = alarms.show;

  function refusedSlot(reason) {
    // the server gave this page no live stream: say so, and never show the last values as live
    state.events.close();
    state.leaving = true;
    setControls(false);
    $("state").textContent = "not live";
    $("state").className = "state fault";
    $("reason").textContent = reason;
    $("rate").textContent = "no updates";
  }

  // what the updates since the last frame changed: drawn once, on the next animation frame
  const shown = {status: null, latency: null, audit: null, events: null, trend: false};
  function draw() {
    if (shown.trend) drawTrends();
    showStatus(shown.status, shown.latency);
    if (shown.audit) showAudit(shown.audit);
    if (shown.events) showEvents(shown.events);
    Object.assign(shown, {events: null, trend: false});
  }

  let frame = 0;
  function scheduleDraw() {
    if (!frame) frame = requestAnimationFrame(() => { frame = 0; draw(); });
  }

  async function start() {
    const answer = await fetch("/api/session", {cache: "no-store"});
    const session = await answer.json();
    if (session.refused) throw new Error(`no session: ${session.refused}`);
    state.session = session;
    state.historyS = session.history;
    state.writable = session.mode !== "read-only";
    document.title = `rtctl · ${session.profile}`;
    $("title").textContent = `${session.profile} / ${session.controller}`;
    $("summary").textContent = session.summary;
    $("period").textContent = `${fmt(session.period * 1e3)} ms`;
    $("mode").textContent = session.mode === "read-only" ? session.write_refusal
      : session.mode === "token" ? "changes need the access token" : "changes allowed (loopback)";
    $("token").hidden = session.mode !== "token";
    $("stop").addEventListener("click", stop);
    $("pause").addEventListener("click", () => setPaused(!state.paused));
    $("csv-window").addEventListener("click", () => download(visibleWindow()));
    $("csv-all").addEventListener("click", () => download(""));
    $("window").addEventListener("change", (e) => { state.windowS = Number(e.target.value); setPaused(false); });
    buildCharts(session.signals);
    buildTables(session.outputs);
    buildHistogram();
    buildParams(session.params);
    const snapshot = await (await fetch("/api/history", {cache: "no-store"})).json();
    state.trend.replaceJson(snapshot.samples, span());      // shown at once; a live stream's history replaces it
    showStatus(snapshot.status, snapshot.latency);
    showAudit(snapshot.audit);
    showEvents(snapshot.events);
    drawTrends();
    if (snapshot.ended) {
      onUpdate({type: "end", run: snapshot.run, status: snapshot.status, latency: snapshot.latency,
                gone: snapshot.gone});
      return;
    }
    state.lastUpdate = performance.now();
    setInterval(watchFreshness, 100);
    state.events = new EventSource(`/api/events?session=${encodeURIComponent(session.session)}`);
    state.events.onmessage = (event) => {
      const message = JSON.parse(event.data);
      if (message.run && message.run !== session.run) { otherRun(message.run); return; }
      if (message.type === "refused") { refusedSlot(message.reason); return; }
      if (message.type === "history") {
        // the trend up to this stream's first update, (re)connected: no hole, no row twice
        state.trend.replace(message.samples, span());
        shown.trend = true;
        scheduleDraw();
        return;
      }
      onUpdate(message);
    };
    window.addEventListener("resize", () => {
      for (const chart of state.charts) chart.setSize({width: chartWidth(), height: chart.height});
    });
  }

  window.addEventListener("DOMContentLoaded", () => {
    start().catch((error) => { $("state").textContent = "no connection"; $("reason").textContent = String(error); });
  });
})();
