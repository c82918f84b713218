// The rtctl dashboard's writes: the online parameters (alone or in groups, applied whole), Stop, and
// when they are enabled.
"use strict";
(() => {
  const R = window.rtctl;
  const {$, state, fmt, element, text, post} = R;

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
      const kind = key.startsWith("group-") ? "group" : "param";
      const apply = element("button", {id: `${kind}-apply-${key.slice(6)}`},
        members.length > 1 ? `Apply group ${members[0].group}` : "Apply");
      const result = element("span", {class: "result", id: `${kind}-result-${key.slice(6)}`});
      apply.addEventListener("click", () => applyGroup(members, result));
      apply.disabled = !state.writable;
      box.append(element("div", {class: "param-actions"}, apply, result));
      host.append(box);
    }
  }

  function showParams(values) {
    // the current values (and raw words); an edit starts from them: a field follows its value until touched
    for (const [name, value] of Object.entries(values)) {
      const p = state.paramsByName[name];
      if (!p) continue;
      text(`param-value-${name}`, fmt(value, 6));
      text(`param-raw-${name}`, `raw ${Math.round((value - p.offset) / p.scale)}`);
      const input = $(`param-input-${name}`);
      if (input.dataset.edited !== "1" && document.activeElement !== input) {
        const shown = fmt(value, 10);
        if (input.value !== shown) input.value = shown;
      }
    }
  }

  R.setControls = (active) => {
    // Stop and Apply only while the run is active, its updates are fresh, and the page may write
    const enabled = state.writable && active && !state.ended && !state.stale && !state.leaving;
    $("stop").disabled = !enabled;
    for (const button of document.querySelectorAll(".param-actions button")) button.disabled = !enabled;
  };

  async function applyGroup(members, result) {
    const values = {};
    for (const p of members) {
      const typed = $(`param-input-${p.name}`).value.trim();
      const value = Number(typed);
      if (typed === "" || !Number.isFinite(value)) {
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
      text("reason", state.notice.text);
    } else if (state.latest && state.latest.state === "active") {
      text("reason", "stop requested…");      // until the run's final status arrives
    }
  }

  R.params = {build: buildParams, show: showParams, stop};
})();
