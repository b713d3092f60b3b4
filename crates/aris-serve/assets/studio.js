// aris studio: sends parameter values to the server and draws what it returns. No physics
// here: every number shown comes from the server (the aris library).
"use strict";
(function () {
  const $ = (id) => document.getElementById(id);
  const SLIDER_STEPS = 1000;
  let model = null;        // /api/model
  let values = {};         // changed values: path -> number (or the raw text when not a number)
  let version = 0;
  let inflight = false, pending = false;
  let fileBroken = false;
  let last = null;         // the last evaluation
  let amp = null, phase = null, time = null;
  let marks = [];          // [{f, label, color}]
  let redraws = 0;

  function fmt(x, d) { return (x === null || x === undefined) ? "–" : Number(x).toFixed(d); }
  function sig(x) { return Number(Number(x).toPrecision(6)); }

  function showError(text) {
    $("error-text").textContent = text;
    $("error").hidden = false;
  }
  function clearError() { $("error").hidden = true; $("error-text").textContent = ""; }

  // Slider position <-> value on the server-given log range (presentation only).
  function toValue(r, pos) { const [lo, hi] = r.slider; return sig(lo * Math.pow(hi / lo, pos / SLIDER_STEPS)); }
  function toPos(r, v) {
    const [lo, hi] = r.slider;
    if (!(v > 0)) return 0;
    return Math.max(0, Math.min(SLIDER_STEPS, Math.round(SLIDER_STEPS * Math.log(v / lo) / Math.log(hi / lo))));
  }

  function buildControls() {
    const tbody = $("params").querySelector("tbody");
    tbody.textContent = "";
    for (const p of model.parameters) {
      const tr = document.createElement("tr");
      tr.dataset.path = p.path;
      const name = document.createElement("td"); name.textContent = p.path;
      const sl = document.createElement("td");
      const num = document.createElement("td");
      const unit = document.createElement("td"); unit.textContent = p.unit;
      const field = document.createElement("input");
      field.type = "text"; field.value = String(p.value); field.id = "num-" + p.path;
      field.title = "accepted: " + p.range.min + " to " + p.range.max + " " + p.unit;
      if (p.range.slider) {
        const s = document.createElement("input");
        s.type = "range"; s.min = "0"; s.max = String(SLIDER_STEPS); s.step = "1";
        s.id = "slider-" + p.path; s.value = String(toPos(p.range, p.value));
        s.addEventListener("input", () => {
          const v = toValue(p.range, Number(s.value));
          field.value = String(v);
          setValue(p, v, tr);
        });
        sl.appendChild(s);
      }
      field.addEventListener("change", () => {
        const t = field.value.trim();
        const v = (t !== "" && isFinite(Number(t))) ? Number(t) : t;
        const s = $("slider-" + p.path);
        if (s && typeof v === "number") s.value = String(toPos(p.range, v));
        setValue(p, v, tr);
      });
      num.appendChild(field);
      tr.append(name, sl, num, unit);
      tbody.appendChild(tr);
    }
  }

  function setValue(p, v, tr) {
    if (v === p.value) delete values[p.path]; else values[p.path] = v;
    tr.classList.toggle("changed", p.path in values);
    schedule();
  }

  function request() {
    const body = { values };
    const from = Number($("from-hz").value), to = Number($("to-hz").value);
    if (from > 0) body.from_hz = from;
    if (to > 0) body.to_hz = to;
    if (!model.rotor_from_file) {
      const b = Number($("blades").value), r = Number($("rpm").value);
      if (Number.isInteger(b) && b > 0) body.blades = b;
      if (r > 0) body.rpm = r;
    }
    return body;
  }

  // At most one request in flight; moves made meanwhile are sent as one when it returns.
  async function schedule() {
    if (!model || fileBroken) return;
    if (inflight) { pending = true; return; }
    inflight = true;
    try {
      const r = await fetch("/api/evaluate", {
        method: "POST", headers: { "content-type": "application/json" },
        body: JSON.stringify(request()),
      });
      const j = await r.json();
      markBad(j);
      if (!r.ok) { showError(j.error); document.body.dataset.lastStatus = String(r.status); }
      else { clearError(); document.body.dataset.lastStatus = "200"; render(j); }
    } catch (e) {
      showError("the server did not answer: " + e);
    } finally {
      inflight = false;
      if (pending) { pending = false; schedule(); }
    }
  }

  function markBad(j) {
    const key = j && j.file_error ? j.file_error.key : null;
    for (const tr of $("params").querySelectorAll("tr")) tr.classList.toggle("bad", key !== null && tr.dataset.path === key);
  }

  function markerPlugin() {
    return {
      hooks: {
        draw: (u) => {
          const ctx = u.ctx;
          ctx.save();
          ctx.font = "12px sans-serif";
          for (const m of marks) {
            const x = u.valToPos(m.f, "x", true);
            if (!(x >= u.bbox.left && x <= u.bbox.left + u.bbox.width)) continue;
            ctx.strokeStyle = m.color; ctx.fillStyle = m.color; ctx.lineWidth = 1.5;
            ctx.setLineDash(m.dash || []);
            ctx.beginPath(); ctx.moveTo(x, u.bbox.top); ctx.lineTo(x, u.bbox.top + u.bbox.height); ctx.stroke();
            ctx.fillText(m.label, x + 3, u.bbox.top + 14 + (m.row || 0) * 14);
          }
          ctx.restore();
        },
      },
    };
  }

  function width() { return Math.max(400, $("amp").parentElement.clientWidth - 24); }

  function ensurePlots(ev) {
    const w = width();
    if (!amp) {
      amp = new uPlot({
        width: w, height: 260, plugins: [markerPlugin()],
        scales: { x: { time: false, distr: 3, range: (u, lo, hi) => [lo, hi] }, y: { distr: 3 } },
        axes: [{ label: "frequency (Hz)" }, { label: "|" + ev.frf.channel + "| (" + ev.frf.unit + ")", size: 70 }],
        series: [{}, { label: "|T|", stroke: "#1f3b57", width: 1.5 }],
      }, [[], []], $("amp"));
      phase = new uPlot({
        width: w, height: 180, plugins: [markerPlugin()],
        scales: { x: { time: false, distr: 3, range: (u, lo, hi) => [lo, hi] } },
        axes: [{ label: "frequency (Hz)" }, { label: "phase (°)", size: 70 }],
        series: [{}, { label: "arg T", stroke: "#7a3b1f", width: 1.5 }],
      }, [[], []], $("phase"));
    }
  }

  function render(ev) {
    last = ev;
    version = ev.version;
    // Tuning.
    const t = $("tuning");
    t.textContent = "";
    for (const iso of ev.tuning) {
      const d = document.createElement("div");
      d.innerHTML =
        '<table><tr><th>antiresonance (model)</th><td class="big antiresonance" data-value=""></td></tr>' +
        '<tr><th>model, undamped</th><td class="undamped"></td></tr>' +
        '<tr><th class="eqx"></th><td class="exact"></td></tr>' +
        '<tr><th class="eqs"></th><td class="simplified"></td></tr>' +
        '<tr><th>resonance (peak |T|)</th><td class="resonance"></td></tr></table><ul></ul>';
      const a = d.querySelector(".antiresonance");
      a.textContent = fmt(iso.model_hz, 4) + " Hz";
      a.dataset.value = String(iso.model_hz);
      if (ev.tuning.length === 1) a.id = "antiresonance";
      d.querySelector(".undamped").textContent = fmt(iso.model_undamped_hz, 4) + " Hz";
      d.querySelector(".eqx").textContent = iso.exact_equation;
      d.querySelector(".exact").textContent = fmt(iso.exact_hz, 4) + " Hz";
      d.querySelector(".eqs").textContent = iso.simplified_equation;
      d.querySelector(".simplified").textContent = fmt(iso.simplified_hz, 4) + " Hz";
      const res = d.querySelector(".resonance");
      res.id = "resonance";
      res.textContent = ev.resonance ? fmt(ev.resonance.frequency_hz, 4) + " Hz, |T| = " + fmt(ev.resonance.peak, 2) : (ev.resonance_note || "–");
      const ul = d.querySelector("ul");
      for (const e of iso.equations) { const li = document.createElement("li"); li.textContent = e; ul.appendChild(li); }
      const h = document.createElement("h3"); h.textContent = iso.name + " (" + iso.type + ")"; h.style.margin = "4px 0";
      t.append(h, d);
    }
    // Marks: antiresonance(s), resonance, rotor harmonics.
    marks = [];
    ev.tuning.forEach((iso) => { if (iso.model_hz) marks.push({ f: iso.model_hz, label: "f_a " + fmt(iso.model_hz, 2), color: "#b00", row: 0 }); });
    if (ev.resonance) marks.push({ f: ev.resonance.frequency_hz, label: "res " + fmt(ev.resonance.frequency_hz, 2), color: "#080", row: 1 });
    ev.harmonics.forEach((h) => marks.push({ f: h.frequency_hz, label: h.label, color: "#888", dash: [4, 3], row: 2 }));
    $("marks").textContent = "Marked: antiresonance (red), resonance (green), rotor harmonics (grey dashed): " +
      ev.harmonics.map((h) => h.label + " = " + fmt(h.frequency_hz, 3) + " Hz, |T| = " + Number(h.magnitude).toPrecision(3)).join("; ") +
      ". Path: " + ev.frf.method;
    ensurePlots(ev);
    amp.setData([ev.frf.frequencies_hz, ev.frf.magnitude]);
    phase.setData([ev.frf.frequencies_hz, ev.frf.phase_deg]);
    renderTime(ev);
    redraws += 1;
    document.body.dataset.redraws = String(redraws);
    const tm = ev.timing;
    $("timing").textContent = "server: " + fmt(tm.total_ms, 1) + " ms (model " + fmt(tm.model_ms, 1) + ", tuning " + fmt(tm.tuning_ms, 1) +
      ", sweep of " + ev.frf.frequencies_hz.length + " points " + fmt(tm.frf_ms, 1) + ", marks " + fmt(tm.marks_ms, 1) + ", time " + fmt(tm.time_ms, 1) + ")";
  }

  function roundUp(x) {
    if (!(x > 0) || !isFinite(x)) return 1;
    const p = Math.pow(10, Math.floor(Math.log10(x)));
    return [1, 2, 5, 10].find((k) => k * p >= x) * p;
  }

  function renderTime(ev) {
    const sel = $("time-channel");
    if (!ev.time.Ok) { $("excitation").textContent = "no time history: " + ev.time.Err; return; }
    const th = ev.time.Ok;
    if (sel.options.length !== th.channels.length) {
      sel.textContent = "";
      for (const c of th.channels) { const o = document.createElement("option"); o.value = c.name; o.textContent = c.name + " (" + c.unit + ")"; sel.appendChild(o); }
      const pref = th.channels.find((c) => c.name === "acc_f");
      if (pref) sel.value = pref.name;
    }
    const c = th.channels.find((c) => c.name === sel.value) || th.channels[0];
    $("excitation").textContent = "excitation: " + th.excitation;
    if (!time) {
      time = new uPlot({
        width: width(), height: 200,
        // Symmetric about zero, ends at a round 1, 2 or 5 × 10^k, so ±end are ticks.
        scales: { x: { time: false }, y: { range: (u, lo, hi) => { const m = roundUp(1.1 * Math.max(Math.abs(lo), Math.abs(hi))); return [-m, m]; } } },
        axes: [{ label: "time (s)" }, { label: c.name + " (" + c.unit + ")", size: 70, values: (u, splits) => splits.map((v) => String(Number(v.toPrecision(3)))) }],
        series: [{}, { label: c.name, stroke: "#1f3b57", width: 1.5 }],
      }, [[], []], $("time"));
    }
    time.axes[1].label = c.name + " (" + c.unit + ")";
    time.series[1].label = c.name;
    time.setData([th.t, c.samples]);
  }

  async function loadModel() {
    const r = await fetch("/api/model");
    const j = await r.json();
    if (!r.ok) { fileBroken = true; showError(j.error); return false; }
    model = j;
    version = j.version;
    fileBroken = false;
    values = {};
    $("title").textContent = model.title || "";
    $("file").textContent = model.file + " (" + model.kind + "): edits to the file on disk reload here";
    $("from-hz").value = String(sig(model.sweep_from_hz));
    $("to-hz").value = String(sig(model.sweep_to_hz));
    $("blades").value = String(model.blades);
    $("rpm").value = String(model.rpm);
    $("blades").disabled = $("rpm").disabled = model.rotor_from_file;
    $("rotor-note").textContent = model.rotor_from_file ? "rotor from the file's [rotor]" :
      "the file has no [rotor]: these mark the harmonics and drive the time history (assumed)";
    const stem = model.file.split("/").pop().replace(/\.toml$/, "");
    if (!$("save-name").value) $("save-name").value = stem + "-studio.toml";
    buildControls();
    return true;
  }

  async function poll() {
    try {
      const r = await fetch("/api/status");
      const s = await r.json();
      if (s.error) {
        fileBroken = true;
        showError(s.error.text);
        document.body.dataset.fileError = "1";
      } else if (fileBroken || s.version !== version) {
        document.body.dataset.fileError = "0";
        if (await loadModel()) { clearError(); schedule(); }
      }
    } catch (e) { /* the server is gone; keep the page */ }
    setTimeout(poll, 700);
  }

  async function save() {
    const r = await fetch("/api/save", {
      method: "POST", headers: { "content-type": "application/json" },
      body: JSON.stringify({ name: $("save-name").value.trim(), values }),
    });
    const j = await r.json();
    $("save-status").textContent = r.ok ? "saved " + j.path + " (" + j.changed + " value(s) changed)" : j.error;
  }

  for (const id of ["from-hz", "to-hz", "blades", "rpm"]) $(id).addEventListener("change", schedule);
  $("time-channel").addEventListener("change", () => { if (last) renderTime(last); });
  $("save").addEventListener("click", save);
  window.addEventListener("resize", () => { if (amp) { const w = width(); amp.setSize({ width: w, height: 260 }); phase.setSize({ width: w, height: 180 }); time && time.setSize({ width: w, height: 200 }); } });
  // For tests and the console: the last evaluation drawn, and whether a request is pending.
  window.arisStudio = { last: () => last, idle: () => !inflight && !pending };
  loadModel().then((ok) => { if (ok) schedule(); setTimeout(poll, 700); });
})();
