// The rtctl dashboard's liveness: the age of the last update and "no data" when the feed stops, the
// updates a second, another run on this address, a refused live slot, and the verdict after the end.
"use strict";
(() => {
  const R = window.rtctl;
  const {$, state, text} = R;
  // no update for this long (and at least 3 refresh intervals): the page says "no data", never "active"
  const STALE_MS = 700;

  function received(now) {
    // an update came at `now` (performance.now(), ms): the page is fresh again
    state.lastUpdate = now;
    if (state.stale) {
      state.stale = false;
      document.body.classList.remove("stale");
    }
    state.messages.push(now);
    while (state.messages.length && state.messages[0] < now - 2000) state.messages.shift();
  }

  function showRate() {
    text("rate", `${(state.messages.length / 2).toFixed(0)} updates/s`);
  }

  function setBadge(shown, kind) {
    text("state", shown);
    $("state").className = `state ${kind}`;
  }

  function watchFreshness() {
    // the age of the last update, and "no data" when the feed stops (web process or runtime gone)
    const age = performance.now() - state.lastUpdate;
    const label = $("age");
    if (state.ended) {
      text("age", "final state");
      label.className = "age";
      return;
    }
    text("age", state.lastUpdate ? `updated ${(age / 1000).toFixed(1)} s ago` : "no update yet");
    const limit = Math.max(STALE_MS, 3000 * state.session.refresh);
    if (age > limit && !state.stale && !state.leaving) {
      R.flushText();                  // the last values received, all of them
      state.stale = true;
      document.body.classList.add("stale");
      setBadge("no data", "stale");
      $("reason").className = "reason fault";
      text("reason", "no update from the runtime: it or its dashboard is gone; " +
        "the values shown are the last received, not live");
      text("rate", "no data");
      R.setControls(false);
    }
    label.className = state.stale ? "age stale" : "age";
  }

  function showVerdict(status, gone) {
    const verdict = $("verdict");
    verdict.hidden = false;
    if (gone) {
      setBadge("runtime gone", "gone");
      verdict.textContent = gone;
      return;
    }
    if (!status) { verdict.textContent = "the run ended before its first status"; return; }
    const why = status.state === "fault" ? `fault: ${status.fault}` : status.stop ? status.stop : status.state;
    verdict.textContent = `run ${state.session.run} ended ${status.state} at cycle ${status.cycle} ` +
      `(t = ${status.t.toFixed(3)} s, ${status.counters.overruns} overruns): ${why}. ` +
      "Final values below; the page is read-only.";
  }

  function otherRun(run) {
    // this address now serves another run: never mix its data into this page's; load it afresh
    if (state.leaving) return;
    state.leaving = true;
    if (state.events) state.events.close();
    R.setControls(false);
    setBadge("another run", "stale");
    text("reason", `this address now serves run ${run} (this page showed ${state.session.run}): reloading`);
    setTimeout(() => window.location.reload(), 1000);
  }

  function refusedSlot(reason) {
    // the server gave this page no live stream: say so, and never show the last values as live
    state.events.close();
    state.leaving = true;
    R.setControls(false);
    setBadge("not live", "fault");
    text("reason", reason);
    text("rate", "no updates");
  }

  R.liveness = {received, showRate, watchFreshness, showVerdict, otherRun, refusedSlot};
})();
