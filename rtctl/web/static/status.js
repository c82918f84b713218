// The rtctl dashboard's status: the state badge and reason, cycle and scan time, the scan statistics,
// the parameters' current values, the outputs as written, and the changes and refusals list.
"use strict";
(() => {
  const R = window.rtctl;
  const {$, state, fmt, element, text, us} = R;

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
    text("state", status.state);
    $("state").className = `state ${status.state}`;
    const reason = $("reason");
    reason.className = status.state === "fault" ? "reason fault" : "reason";
    R.setText(reason, status.state === "fault" ? `fault: ${status.fault}`
      : status.state === "stopped" ? `stopped: ${status.stop}`
      : state.notice && performance.now() < state.notice.until ? state.notice.text : "");
    text("cycle", status.cycle.toLocaleString("en"));
    text("time", `${status.t.toFixed(3)} s`);
    R.setControls(status.state === "active");

    const h = status.histograms, c = status.counters;
    const cells = {
      "stat-latency-median": us(latency && latency.p50), "stat-latency-p99": us(latency && latency.p99),
      "stat-latency-p999": us(latency && latency["p99.9"]), "stat-latency-max": us(h.latency.max),
      "stat-cycle-median": us(h.cycle.mean), "stat-cycle-max": us(h.cycle.max),
      "stat-program-median": us(h.program.mean), "stat-program-max": us(h.program.max),
    };
    for (const [id, value] of Object.entries(cells)) text(id, fmt(value, 4));
    const counters = {
      "stat-cycles": c.cycles, "stat-overruns": `${c.overruns} (${c.overruns_runtime} / ${c.overruns_host})`,
      "stat-missed": c.missed_slots, "stat-io": c.io_bad_cycles, "stat-received": latency ? latency.count : 0,
      "stat-lost": status.lost,
    };
    for (const [id, value] of Object.entries(counters)) text(id, String(value));
    R.params.show(status.params);
    for (const [name, value] of Object.entries(status.outputs)) text(`output-${name}`, fmt(value, 6));
    $("outputs-note").hidden = status.state === "active" || status.state === "configured";
  }

  function showAudit(entries) {
    const shown = JSON.stringify(entries);
    if (shown === state.auditShown) return;
    state.auditShown = shown;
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

  R.status = {buildTables, show: showStatus, showAudit};
})();
