// The rtctl dashboard page's shared state and helpers (number formats, elements, text, writes).
// Loaded first of the page's scripts; each later one adds its part to window.rtctl (charts.js, status.js,
// params.js, liveness.js) and dashboard.js starts the page.
"use strict";
(() => {
  const $ = (id) => document.getElementById(id);
  const state = {
    session: null, charts: [], histogram: null, trend: null, paused: false, windowS: 10,
    historyS: 120, ended: false, messages: [], events: null, writable: false, latest: null,
    lastUpdate: 0, stale: false, leaving: false, auditShown: null, histogramCount: null,
  };

  function fmt(v, digits = 5) {
    if (v === null || v === undefined || Number.isNaN(v)) return "–";
    if (v === 0) return "0";
    const a = Math.abs(v);
    if (a >= 1e5 || a < 1e-3) return v.toExponential(3);
    return Number(v.toPrecision(digits)).toString();
  }

  function element(tag, attrs = {}, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) {
      if (k === "class") e.className = v; else e.setAttribute(k, v);
    }
    for (const c of children) e.append(c);
    return e;
  }

  // the text last written to each element: an unchanged value touches no node (no style or layout work)
  const written = new WeakMap();
  function setText(node, value) {
    if (written.get(node) === value) return;
    written.set(node, value);
    node.textContent = value;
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

  window.rtctl = {
    $, state, fmt, element, setText, post,
    text: (id, value) => setText($(id), value),
    us: (ns) => (ns === null || ns === undefined ? null : ns / 1e3),
    // element ids of a trend signal: its kind and name (an output and a trace may share a name)
    signalId: (signal) => `${signal.kind}-${signal.name}`,
    shownValue(signal, v) {
      // a code signal (region, mode) by its name from the profile's status: entry, else the number
      if (!signal.names.length || v === null || v === undefined || Number.isNaN(v)) return fmt(v);
      const code = Math.round(v);
      return code >= 0 && code < signal.names.length ? signal.names[code] : fmt(v);
    },
  };
})();
