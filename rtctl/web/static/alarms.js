// The rtctl dashboard's alarms and events list: open alarms on top with Acknowledge, then every event.
// Loaded before dashboard.js; window.rtctlAlarms(ui) returns {show(events)} for the page's own helpers.
"use strict";
window.rtctlAlarms = ({$, element, post, writable, showAudit}) => {
  function showEvents(events) {
    // the unacknowledged alarms on top, each with its Acknowledge button; then the list, newest first
    const alarms = $("alarms");
    alarms.textContent = "";
    for (const e of events.filter((x) => x.severity === "alarm" && !x.acked)) {
      const button = element("button", {id: `ack-${e.id}`}, "Acknowledge");
      button.disabled = !writable();
      button.addEventListener("click", () => acknowledge(e.id, button));
      alarms.append(element("div", {class: "alarm", id: `alarm-${e.id}`},
        element("span", {}, `${eventTime(e)}  ${e.text}`), button));
    }
    const list = $("events");
    list.textContent = "";
    if (!events.length) list.append(element("li", {class: "empty"}, "none yet"));
    for (const e of events.slice().reverse()) {
      const acked = e.acked ? ` — acknowledged by ${e.acked.by}` : "";
      list.append(element("li", {class: `${e.severity}${e.acked ? " acked" : ""}`, id: `event-${e.id}`},
        `${eventTime(e)}  ${e.text}${acked}`));
    }
  }

  function eventTime(e) {
    const wall = new Date(e.wall * 1000).toLocaleTimeString("en-GB");
    return e.cycle === null ? wall : `${wall} cycle ${e.cycle}`;
  }

  async function acknowledge(id, button) {
    button.disabled = true;
    const answer = await post("/api/ack", {id});
    if (answer.refused) {
      button.disabled = false;
      button.textContent = "Acknowledge (refused)";
      button.title = answer.refused;
      return;
    }
    // the list and the audit as the server has them now: after the run's end (the linger) no update comes
    const snapshot = await (await fetch("/api/history", {cache: "no-store"})).json();
    showEvents(snapshot.events);
    showAudit(snapshot.audit);
  }

  return {show: showEvents};
};
