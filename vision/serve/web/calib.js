// Colour calibration (the thesis's NaoCalib): per-class H/S/V ranges with the frame's
// histograms, pixel read-out, widen-to-pixel, set-from-region and automatic proposals. The
// table is rebuilt on the robot (LutEditor) and the classification comes back live.
"use strict";

const $ = (id) => document.getElementById(id);
const RANGES = [["hue", 359], ["saturation", 255], ["value", 255]];
const state = {
  hello: null, classes: new Map(), current: null, record: null, frameSize: [640, 480],
  index: null, pendingEdit: null, editing: false, waitVersion: null, editStart: 0,
  ballMode: false, drag: null, hoverBusy: false, hoverNext: null, histograms: null,
};

function message(text, ok = true) {
  $("message").textContent = text;
  $("message").style.color = ok ? "#b8bb26" : "#fb4934";
}

function buildClasses() {
  const box = $("classes");
  box.innerHTML = "";
  for (const c of state.classes.values()) {
    const rgb = state.hello.palette[1 << c.bit];
    const label = document.createElement("label");
    label.innerHTML = `<input type="radio" name="class" value="${c.name}"> <span class="swatch" style="background:rgb(${rgb})"></span> ${c.name}`;
    label.querySelector("input").addEventListener("change", () => selectClass(c.name));
    box.appendChild(label);
  }
}

function selectClass(name) {
  state.current = name;
  document.querySelector(`input[name=class][value="${name}"]`).checked = true;
  showSliders();
  drawHistograms();
  redrawIndex();
}

function showSliders() {
  const c = state.classes.get(state.current);
  const box = $("sliders");
  if (!box.children.length) {
    for (const [key, top] of RANGES) {
      for (const end of [0, 1]) {
        const label = document.createElement("label");
        label.innerHTML = `<span>${key.slice(0, 3)} ${end ? "max" : "min"}</span><input type="range" min="0" max="${top}" id="${key}-${end}"><output id="${key}-${end}-out"></output>`;
        label.querySelector("input").addEventListener("input", sliderMoved);
        box.appendChild(label);
      }
    }
  }
  for (const [key] of RANGES) {
    for (const end of [0, 1]) {
      $(`${key}-${end}`).value = c[key][end];
      $(`${key}-${end}-out`).textContent = c[key][end];
    }
  }
  const wraps = c.hue[0] > c.hue[1] ? " (wraps through 0)" : "";
  $("ranges").textContent = `${c.name}: H ${c.hue[0]}..${c.hue[1]}${wraps}, S ${c.saturation[0]}..${c.saturation[1]}, V ${c.value[0]}..${c.value[1]}`;
}

function sliderMoved() {
  const c = state.classes.get(state.current);
  const edit = { type: "set_class", name: c.name };
  for (const [key] of RANGES) edit[key] = [parseInt($(`${key}-0`).value, 10), parseInt($(`${key}-1`).value, 10)];
  state.classes.set(c.name, { ...c, hue: edit.hue, saturation: edit.saturation, value: edit.value });
  showSliders();
  drawHistograms();
  state.editStart = performance.now();
  sendEdit(edit);
}

async function sendEdit(edit) {
  // One change in flight at a time; the newest waiting one replaces older ones.
  if (state.editing) { state.pendingEdit = edit; return; }
  state.editing = true;
  const reply = await connection.request(edit);
  classChanged(reply);
  state.editing = false;
  if (state.pendingEdit) { const next = state.pendingEdit; state.pendingEdit = null; sendEdit(next); }
}

function classChanged(reply) {
  if (!reply.ok) { message(reply.error, false); return; }
  state.classes.set(reply.class.name, reply.class);
  state.waitVersion = reply.lut_version;
  // (an older answer while the slider is still moving must not pull it back)
  if (reply.class.name === state.current && !state.pendingEdit) showSliders();
  drawHistograms();
}

function redrawIndex() {
  if (!state.index) return;
  const only = $("only").checked && state.current ? 1 << state.classes.get(state.current).bit : 0;
  HV.drawIndex($("index"), state.index, state.hello.palette, only);
}

function drawHistograms() {
  const h = state.histograms;
  if (!h || !state.current) return;
  const c = state.classes.get(state.current);
  const draw = (id, counts, binWidth, range, top) => {
    const canvas = $(id), ctx = canvas.getContext("2d");
    const w = canvas.width, height = canvas.height;
    ctx.clearRect(0, 0, w, height);
    const inRange = (v) => (range[0] <= range[1] ? v >= range[0] && v <= range[1] : v >= range[0] || v <= range[1]);
    const peak = Math.max(1, ...counts);
    const bar = w / counts.length;
    counts.forEach((n, i) => {
      const v = i * binWidth + binWidth / 2;
      ctx.fillStyle = inRange(v) ? "#fabd2f" : "#665c54";
      const hgt = (Math.log1p(n) / Math.log1p(peak)) * (height - 10);
      ctx.fillRect(i * bar, height - hgt, Math.max(bar - 0.5, 1), hgt);
    });
    ctx.fillStyle = "#ebdbb2";
    ctx.fillText(`${id.slice(-1).toUpperCase()} 0..${top}`, 2, 10);
  };
  draw("hist-h", h.h, 4, c.hue, 359);
  draw("hist-s", h.s, 4, c.saturation, 255);
  draw("hist-v", h.v, 4, c.value, 255);
}

async function refreshHistograms() {
  const reply = await connection.request({ type: "histograms" });
  if (reply.ok) { state.histograms = reply.histograms; drawHistograms(); }
}

function showPixel(reply) {
  if (!reply.ok) return;
  const box = $("pixel-info");
  box.classList.remove("muted");
  box.dataset.x = reply.x; box.dataset.y = reply.y;
  box.dataset.answers = (parseInt(box.dataset.answers || "0", 10) + 1).toString();
  box.dataset.yuv = reply.yuv.join(","); box.dataset.hsv = reply.hsv.join(",");
  box.dataset.classes = reply.classes.join(",");
  box.textContent = `(${reply.x}, ${reply.y})  Y U V ${reply.yuv.join(" ")}  H S V ${reply.hsv.join(" ")}  classes: ${reply.classes.join(", ") || "none"}`;
}

async function hover(point) {
  // One pixel request in flight; the newest pointer position waits for it.
  if (state.hoverBusy) { state.hoverNext = point; return; }
  state.hoverBusy = true;
  showPixel(await connection.request({ type: "pixel", x: point[0], y: point[1] }));
  state.hoverBusy = false;
  if (state.hoverNext) { const next = state.hoverNext; state.hoverNext = null; hover(next); }
}

const connection = new HV.Connection({
  hello: (m) => {
    state.hello = m.payload;
    state.frameSize = m.payload.frame_size || state.frameSize;
    $("camera").textContent = m.payload.camera;
    $("config-path").textContent = m.payload.can_save ? `to ${m.payload.config_path}` : "(started without --config: cannot save)";
    $("save").disabled = !m.payload.can_save;
    for (const c of m.payload.classes) state.classes.set(c.name, c);
    buildClasses();
    selectClass(state.classes.has(m.payload.roles.ball) ? m.payload.roles.ball : m.payload.classes[0].name);
    connection.request({ type: "subscribe", streams: ["raw", "index"], raw_format: "jpeg", quality: 90 });
    refreshHistograms();
  },
  frame: (m) => {
    state.record = m.payload;
    $("sequence").textContent = m.payload.sequence + (m.payload.frozen ? " (frozen)" : "");
    $("sequence").dataset.cameraSequence = m.payload.camera_sequence;
    $("sequence").dataset.lutVersion = m.payload.lut_version;
  },
  raw_jpeg: (m) => HV.drawPicture($("raw"), m.payload, "image/jpeg").then(drawDrag),
  index: async (m) => {
    state.index = await HV.inflateIndex(m.payload);
    redrawIndex();
    const record = state.record;
    if (state.waitVersion !== null && record && record.lut_version >= state.waitVersion) {
      const ms = performance.now() - state.editStart;
      $("latency").textContent = `new classification in ${ms.toFixed(0)} ms`;
      $("latency").dataset.ms = ms.toFixed(1);
      $("latency").dataset.version = record.lut_version;
      state.waitVersion = null;
    }
  },
}, (text) => { $("connection").textContent = text; });

function drawDrag() {
  const d = state.drag;
  if (!d || !d.moved) return;
  const ctx = $("raw").getContext("2d");
  ctx.strokeStyle = "#fff";
  ctx.setLineDash([4, 3]);
  ctx.strokeRect(d.start[0], d.start[1], d.end[0] - d.start[0], d.end[1] - d.start[1]);
  ctx.setLineDash([]);
}

const raw = $("raw");
raw.addEventListener("mousemove", (event) => {
  const point = HV.canvasPoint(raw, event, state.frameSize);
  if (state.drag) {
    state.drag.end = point;
    state.drag.moved = state.drag.moved || Math.abs(point[0] - state.drag.start[0]) + Math.abs(point[1] - state.drag.start[1]) > 3;
    drawDrag();
  }
  hover(point);
});
raw.addEventListener("mousedown", (event) => {
  if (event.shiftKey || state.ballMode) return;
  const point = HV.canvasPoint(raw, event, state.frameSize);
  state.drag = { start: point, end: point, moved: false };
});
raw.addEventListener("mouseup", async (event) => {
  const drag = state.drag;
  state.drag = null;
  if (drag && drag.moved && state.current) {
    state.editStart = performance.now();
    const reply = await connection.request({ type: "region", name: state.current, rect: [...drag.start, ...drag.end] });
    classChanged(reply);
    if (reply.ok) message(`${state.current} set from the region`);
  }
});
raw.addEventListener("click", async (event) => {
  const [x, y] = HV.canvasPoint(raw, event, state.frameSize);
  if (state.ballMode) {
    state.ballMode = false;
    state.editStart = performance.now();
    const reply = await connection.request({ type: "auto", what: "ball", x, y });
    classChanged(reply);
    if (reply.ok) { message(`proposed ${reply.class.name} from the clicked ball`); selectClass(reply.class.name); }
  } else if (event.shiftKey && state.current) {
    state.editStart = performance.now();
    const reply = await connection.request({ type: "widen", name: state.current, x, y });
    classChanged(reply);
    if (reply.ok) message(`${state.current} widened to (${x}, ${y})`);
  }
});

async function auto(what) {
  state.editStart = performance.now();
  const reply = await connection.request({ type: "auto", what });
  classChanged(reply);
  if (reply.ok) { message(`proposed ${reply.class.name}`); selectClass(reply.class.name); }
}
async function autoAll() {
  state.editStart = performance.now();
  const reply = await connection.request({ type: "auto", what: "all" });
  if (!reply.ok) { message(reply.error, false); return; }
  for (const c of reply.classes) classChanged({ ok: true, class: c, lut_version: reply.lut_version });
  message(Object.entries(reply.found).map(([name, what]) => `${name}: ${what}`).join("; "));
}
$("auto-field").addEventListener("click", () => auto("field"));
$("auto-all").addEventListener("click", autoAll);
$("auto-white").addEventListener("click", () => auto("white"));
$("auto-ball").addEventListener("click", () => { state.ballMode = true; message("click the ball in the frame"); });
$("freeze").addEventListener("change", async () => {
  await connection.request({ type: "freeze", on: $("freeze").checked });
  refreshHistograms();
});
$("only").addEventListener("change", redrawIndex);

async function save() {
  const reply = await connection.request({ type: "save" });
  if (reply.ok) message(`saved ${reply.path}${reply.backup ? ` (previous file kept as ${reply.backup})` : ""}`);
  else message(reply.error, false);
}
$("save").addEventListener("click", save);

document.addEventListener("keydown", (event) => {
  if (event.target.tagName === "INPUT" && event.target.type === "number") return;
  const key = event.key.toLowerCase();
  const toggle = (id) => { $(id).style.display = $(id).style.display === "none" ? "" : "none"; };
  if (key === "y") toggle("sliders");
  else if (key === "i") toggle("pixel-info");
  else if (key === "u") save();
  else if (key === "f") { $("freeze").checked = !$("freeze").checked; $("freeze").dispatchEvent(new Event("change")); }
  else if (key === "q") { connection.close(); message("closed: reload the page to start again"); }
});
setInterval(() => { if (!$("freeze").checked) refreshHistograms(); }, 1000);
$("viewer-link").href = "./" + location.search;
