// The rtctl dashboard page: live trends (uPlot), scan statistics, online parameters, stop.
// Everything comes from this page's own origin: /api/session, /api/history, /api/events (SSE).
// Updates are applied as they arrive (the trend rows appended, static/trend.js); what they change is
// drawn in one animation frame callback, at most once a frame: the charts every frame, the text (values,
// statistics, parameters, outputs) at most every TEXT_MS, on a state change at once.
// The parts: page.js (state, helpers), charts.js, status.js, params.js, liveness.js, alarms.js, trend.js.
"use strict";
(() => {
  const R = window.rtctl;
  const {$, state, fmt, text} = R;
  const {charts, liveness} = R;
  // the text on the page changes at most this often, ms (a text change costs style and layout work)
  const TEXT_MS = 250;

  // the rows kept: the history, and while paused every row since (the zoomed range stays)
  const span = () => (state.paused ? Infinity : state.historyS);

  // the alarms and events list (static/alarms.js), drawn with this page's helpers
  const alarms = window.rtctlAlarms({$, element: R.element, post: R.post, writable: () => state.writable,
                                     showAudit: R.status.showAudit});

  // what the updates since the last frame changed: drawn once, on the next animation frame
  const shown = {status: null, latency: null, audit: null, events: null, trend: false, text: false};
  let textAt = -Infinity, textState = null;

  function draw(now = performance.now()) {
    if (shown.trend) charts.drawTrends();
    const changed = shown.status && shown.status.state !== textState;
    if (shown.text && (changed || now - textAt >= TEXT_MS)) flushText(now);
    if (shown.events) alarms.show(shown.events);
    Object.assign(shown, {events: null, trend: false});
  }

  function flushText(now = performance.now()) {
    // every text the updates so far changed
    textAt = now;
    textState = shown.status && shown.status.state;
    shown.text = false;
    charts.showValues();
    R.status.show(shown.status, shown.latency);
    charts.drawHistogram(shown.latency);
    if (shown.audit) R.status.showAudit(shown.audit);
    if (!state.stale && !state.ended && !state.leaving) liveness.showRate();
  }
  R.flushText = () => { if (shown.text) flushText(); };

  let frame = 0;
  function scheduleDraw() {
    if (!frame) frame = requestAnimationFrame((now) => { frame = 0; draw(now); });
  }

  function onUpdate(message) {
    if (message.run && message.run !== state.session.run) { liveness.otherRun(message.run); return; }
    liveness.received(performance.now());
    if (message.samples) state.trend.append(message.samples, span());
    // the newest of each, shown on the next frame (events come only when they changed: kept until shown)
    Object.assign(shown, {status: message.status, latency: message.latency, audit: message.audit || shown.audit,
                          events: message.events || shown.events, trend: shown.trend || Boolean(message.samples),
                          text: true});
    if (message.type !== "end") { scheduleDraw(); return; }
    draw();
    R.flushText();
    state.ended = true;
    if (state.events) state.events.close();
    text("rate", "run ended");
    R.setControls(false);
    liveness.showVerdict(message.status, message.gone);
  }

  function onMessage(event) {
    const message = JSON.parse(event.data);
    if (message.run && message.run !== state.session.run) { liveness.otherRun(message.run); return; }
    if (message.type === "refused") { liveness.refusedSlot(message.reason); return; }
    if (message.type === "history") {
      // the trend up to this stream's first update, (re)connected: no hole, no row twice
      state.trend.replace(message.samples, span());
      shown.trend = true;
      scheduleDraw();
      return;
    }
    onUpdate(message);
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
    $("stop").addEventListener("click", R.params.stop);
    $("pause").addEventListener("click", () => charts.setPaused(!state.paused));
    $("csv-window").addEventListener("click", () => charts.download(charts.visibleWindow()));
    $("csv-all").addEventListener("click", () => charts.download(""));
    $("window").addEventListener("change", (e) => { state.windowS = Number(e.target.value); charts.setPaused(false); });
    charts.buildCharts(session.signals);
    R.status.buildTables(session.outputs);
    charts.buildHistogram();
    R.params.build(session.params);
    const snapshot = await (await fetch("/api/history", {cache: "no-store"})).json();
    state.trend.replaceJson(snapshot.samples, span());      // shown at once; a live stream's history replaces it
    Object.assign(shown, {status: snapshot.status, latency: snapshot.latency, audit: snapshot.audit,
                          events: snapshot.events, trend: true, text: true});
    draw();
    if (snapshot.ended) {
      onUpdate({type: "end", run: snapshot.run, status: snapshot.status, latency: snapshot.latency,
                gone: snapshot.gone});
      return;
    }
    state.lastUpdate = performance.now();
    setInterval(liveness.watchFreshness, 100);
    state.events = new EventSource(`/api/events?session=${encodeURIComponent(session.session)}`);
    state.events.onmessage = onMessage;
  }

  window.addEventListener("DOMContentLoaded", () => {
    start().catch((error) => { text("state", "no connection"); text("reason", String(error)); });
  });
})();
