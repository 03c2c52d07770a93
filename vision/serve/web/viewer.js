// The viewer (the thesis's NaoViewer): raw, index and painted images, overlays, detections,
// timings, camera settings, the calibration daemon's state and recording on the robot.
"use strict";

const $ = (id) => document.getElementById(id);
const STAGE_COLOURS = ["#fb4934", "#b8bb26", "#fabd2f", "#83a598", "#d3869b", "#8ec07c", "#fe8019", "#bdae93", "#458588"];
const state = { hello: null, record: null, index: null, timings: [], fps: [], shown: [], overlays: new Set(["ball", "goals", "lines", "boundary"]) };

function overlay(canvas, record, scale) {
  if (!record) return;
  const ctx = canvas.getContext("2d");
  const d = record.detections;
  ctx.lineWidth = Math.max(1, scale);
  if (state.overlays.has("boundary") && record.boundary) {
    ctx.strokeStyle = "#fabd2f";
    ctx.beginPath();
    record.boundary.forEach((row, i) => {
      const x = i * record.boundary_step * scale, y = row * scale;
      if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
    });
    ctx.stroke();
  }
  if (state.overlays.has("lines")) {
    ctx.fillStyle = "#000";
    for (const [x, y] of record.line_points) ctx.fillRect(x * scale - scale, y * scale - scale, 2 * scale, 2 * scale);
  }
  if (state.overlays.has("goals")) {
    for (const goal of d.goals) {
      ctx.strokeStyle = goal.colour === "yellow" ? "#ff0" : "#0af";
      for (const [x, y] of goal.posts) {
        ctx.beginPath(); ctx.moveTo(x * scale, 0); ctx.lineTo(x * scale, y * scale); ctx.stroke();
      }
    }
  }
  if (state.overlays.has("ball") && d.ball) {
    ctx.strokeStyle = d.ball.tracked ? "#f0f" : "#f00";
    ctx.beginPath();
    ctx.arc(d.ball.centre[0] * scale, d.ball.centre[1] * scale, Math.max(d.ball.radius, 2) * scale, 0, 2 * Math.PI);
    ctx.stroke();
  }
}

function describe(record) {
  const d = record.detections;
  const lines = [];
  if (d.ball) {
    let text = `${d.ball.tracked ? "tracked ball" : "ball"} at (${d.ball.centre[0]}, ${d.ball.centre[1]}) r ${d.ball.radius}`;
    if (d.ball.position_m) text += `, ${d.ball.position_m[0]} m ahead, ${d.ball.position_m[1]} m left`;
    else if (d.ball.distance_m) text += `, ${d.ball.distance_m} m away`;
    lines.push(text);
  } else lines.push("no ball");
  for (const g of d.goals) {
    let text = `${g.colour} goal, ${g.posts.length} post(s) at (${g.centre[0]}, ${g.centre[1]})`;
    if (g.distance_m) text += `, ${g.distance_m} m, bearing ${g.bearing_deg}°`;
    lines.push(text);
  }
  lines.push(`${d.line_points} line points`);
  return lines.map((l) => `<div>${l}</div>`).join("");
}

function plotTimings() {
  const canvas = $("timings"), ctx = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height;
  ctx.clearRect(0, 0, w, h);
  if (!state.timings.length) return;
  const stages = Object.keys(state.timings[state.timings.length - 1]);
  const totals = state.timings.map((t) => Object.values(t).reduce((a, b) => a + b, 0));
  const top = Math.max(1, ...totals) * 1.1;
  const bar = w / 120;
  state.timings.forEach((t, i) => {
    let y = h;
    stages.forEach((s, k) => {
      const height = ((t[s] || 0) / top) * h;
      ctx.fillStyle = STAGE_COLOURS[k % STAGE_COLOURS.length];
      ctx.fillRect(i * bar, y - height, Math.max(bar - 0.5, 1), height);
      y -= height;
    });
  });
  ctx.fillStyle = "#ebdbb2";
  ctx.fillText(`${top.toFixed(1)} ms`, 2, 10);
  // the loop's frame rate over the same frames, on its own scale (right)
  const fpsTop = Math.max(1, ...state.fps) * 1.1;
  ctx.strokeStyle = "#ebdbb2";
  ctx.beginPath();
  state.fps.forEach((f, i) => {
    const x = i * bar + bar / 2, y = h - (f / fpsTop) * h;
    if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
  });
  ctx.stroke();
  ctx.textAlign = "right";
  ctx.fillText(`${fpsTop.toFixed(0)} frames/s —`, w - 2, 10);
  ctx.textAlign = "left";
  $("legend").innerHTML = stages.map((s, k) => `<span style="color:${STAGE_COLOURS[k % STAGE_COLOURS.length]}">■ ${s}</span>`).join(" ");
}

function showRecord(record) {
  state.record = record;
  $("sequence").textContent = record.sequence;
  $("fps").textContent = record.loop_fps.toFixed(1);
  $("dropped").textContent = record.dropped;
  $("detections").innerHTML = describe(record);
  state.timings.push(record.timings_ms);
  state.fps.push(record.loop_fps);
  if (state.timings.length > 120) { state.timings.shift(); state.fps.shift(); }
  const now = performance.now();
  state.shown.push(now);
  while (state.shown.length && now - state.shown[0] > 2000) state.shown.shift();
  $("shown-fps").textContent = (state.shown.length / 2).toFixed(1);
  plotTimings();
  $("settings").innerHTML = Object.entries(record.settings).map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join("");
  const c = record.camctl;
  $("camctl").textContent = !c ? "not running" : `${c.same_camera ? "" : "(on another camera, " + c.camera + ") "}${c.state}${c.reason ? " — " + c.reason : ""}, MSV ${c.msv ?? "–"}, U ${c.u ?? "–"}, V ${c.v ?? "–"}`;
  showRecording(record.recording);
}

function showRecording(status) {
  const button = $("record");
  // A record sent before the recording stopped can arrive after the stop's reply: it must not
  // bring back the stopped recording's progress over the "wrote ... replay it with" line.
  if (status && status.path === state.stopped) status = null;
  if (status) {
    button.textContent = "stop recording";
    button.classList.add("on");
    $("recording").textContent = `${status.file}: ${(status.bytes / 1e6).toFixed(1)} MB, ${status.frames} frames${status.dropped ? `, ${status.dropped} dropped` : ""}${status.error ? " — " + status.error : ""}`;
  } else {
    button.textContent = "record";
    button.classList.remove("on");
  }
}

// Frame pixels per index pixel: 2 for a subsampled 640x480 frame, 1 for a 320x240 one
// classified at every pixel.
function rawScale() {
  const r = state.record;
  return r && r.index_size ? r.frame_size[0] / r.index_size[0] : 2;
}

const connection = new HV.Connection({
  hello: (m) => {
    state.hello = m.payload;
    $("camera").textContent = m.payload.camera;
    subscribe();
  },
  frame: (m) => showRecord(m.payload),
  raw_jpeg: (m) => HV.drawPicture($("raw"), m.payload, "image/jpeg").then(() => overlay($("raw"), state.record, rawScale())),
  raw_png: (m) => HV.drawPicture($("raw"), m.payload, "image/png").then(() => overlay($("raw"), state.record, rawScale())),
  index: async (m) => {
    HV.drawIndex($("index"), await HV.inflateIndex(m.payload), state.hello.palette, 0);
    overlay($("index"), state.record, 1);
  },
  painted: (m) => HV.drawPicture($("painted"), m.payload, "image/png"),
}, (text) => { $("connection").textContent = text; });

function subscribe() {
  const streams = [...document.querySelectorAll("[data-panel]")].filter((b) => b.checked).map((b) => b.dataset.panel);
  const quality = Math.min(100, Math.max(1, parseInt($("quality").value, 10) || 75));
  connection.request({ type: "subscribe", streams, raw_format: "jpeg", quality });
}

document.querySelectorAll("[data-panel]").forEach((box) => box.addEventListener("change", () => {
  $(`panel-${box.dataset.panel}`).classList.toggle("hidden", !box.checked);
  subscribe();  // a hidden image is not encoded for this page
}));
document.querySelectorAll("[data-overlay]").forEach((box) => box.addEventListener("change", () => {
  if (box.checked) state.overlays.add(box.dataset.overlay); else state.overlays.delete(box.dataset.overlay);
}));
$("quality").addEventListener("change", subscribe);
$("record").addEventListener("click", async () => {
  const on = !$("record").classList.contains("on");  // what the page shows, not a stale record
  const reply = await connection.request({ type: "record", on });
  if (!reply.ok) $("recording").textContent = reply.error;
  else if (!on && reply.recording) {
    state.stopped = reply.recording.path;
    $("recording").textContent = `wrote ${reply.recording.path} (${(reply.recording.bytes / 1e6).toFixed(1)} MB, ${reply.recording.frames} frames): replay it with --camera file://${reply.recording.path}`;
  }
  showRecording(on ? reply.recording : null);
});
$("calib-link").href = "calib" + location.search;
