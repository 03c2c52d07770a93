// The labelling page (/label): step through the served recording's or folder's frames, draw
// the ball (drag from its centre to its edge), tick the goals in view and save; each save
// writes labels.json beside the frames for `vision eval --frames` (vision/serve/label_desk.py).
"use strict";

const page = {
  frames: [], goalColours: [], k: 0,
  want: 0,            // the frame asked for last: keys pressed quickly step on from it
  frame: null,        // the server's answer for frame k: size, label, proposal
  image: null,        // its picture
  balls: [], goals: new Set(), edited: false,
  drag: null,
};

const $ = (id) => document.getElementById(id);
const canvas = $("frame");

function say(text, isError) {
  const box = $("message");
  box.textContent = text;
  box.className = isError ? "message error" : "message";
}

async function answer(response) {
  if (!response.ok) throw new Error((await response.text()).trim() || response.statusText);
  return response.json();
}

async function start() {
  const list = await answer(await fetch("label/api/frames"));
  if (list.problem) {
    $("problem").hidden = false;
    $("problem").textContent = list.problem;
    return;
  }
  page.frames = list.frames;
  page.goalColours = list.goal_colours;
  $("where").textContent = `labels: ${list.labels_file}`;
  const goals = $("goals");
  page.goalColours.forEach((colour, i) => {
    const label = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox";
    box.dataset.colour = colour;
    const key = document.createElement("kbd");
    key.textContent = String(i + 1);
    label.append(box, ` ${colour} (`, key, ") ");
    goals.appendChild(label);
  });
  goals.addEventListener("change", (event) => {
    const colour = event.target.dataset.colour;
    if (event.target.checked) page.goals.add(colour); else page.goals.delete(colour);
    page.edited = true;
    showState();
  });
  const first = page.frames.findIndex((f) => !f.labelled);
  await go(first < 0 ? 0 : first);
  canvas.focus();
}

function go(k) {
  page.want = Math.max(0, Math.min(k, page.frames.length - 1));
  return show(page.want);
}

async function show(k) {
  const frame = await answer(await fetch(`label/api/frame/${k}`));
  const bitmap = await createImageBitmap(await (await fetch(`label/api/image/${k}`)).blob());
  if (k !== page.want) return;  // another frame was asked for meanwhile
  page.k = k;
  page.frame = frame;
  page.image = bitmap;
  // Start from the saved label, else from the detector's proposal: the user only corrects it.
  const start = frame.label || frame.proposal;
  page.balls = (start.balls || []).map((b) => ({ ...b }));
  page.goals = new Set(start.goals || []);
  page.edited = false;
  canvas.width = frame.width;
  canvas.height = frame.height;
  // small frames drawn larger, so that a far ball can be hit
  canvas.style.width = `${frame.width < 480 ? 2 * frame.width : frame.width}px`;
  for (const box of document.querySelectorAll("#goals input")) {
    box.checked = page.goals.has(box.dataset.colour);
  }
  $("partial").checked = page.balls.length > 0 && page.balls[0].full === false;
  $("position").textContent = `${k + 1} of ${page.frames.length}`;
  showState();
  draw();
}

function showState() {
  const frame = page.frame;
  const what = frame.label ? "labelled" : "not labelled yet: the proposal is drawn";
  const name = frame.index === null ? frame.file : `${frame.file} #${frame.index}`;
  const ball = page.balls.length
    ? page.balls.map((b) => `ball (${b.x.toFixed(1)}, ${b.y.toFixed(1)}) r ${b.r.toFixed(1)}${b.full ? "" : ", partial"}`).join("; ")
    : "no ball";
  const goals = page.goals.size ? [...page.goals].join(", ") : "no goal";
  $("state").textContent = `${name}: ${what}${page.edited ? " (edited)" : ""}. ${ball}; ${goals}.`;
  $("count").textContent = `${page.frames.filter((f) => f.labelled).length} labelled`;
}

function draw() {
  const ctx = canvas.getContext("2d");
  ctx.drawImage(page.image, 0, 0);
  const proposal = page.frame.proposal.balls;
  ctx.lineWidth = Math.max(1, canvas.width / 320);
  ctx.setLineDash([4, 3]);
  ctx.strokeStyle = "#ff9900";
  for (const b of proposal) circle(ctx, b);
  ctx.setLineDash([]);
  ctx.strokeStyle = page.frame.label || page.edited ? "#00ff66" : "#ffffff";
  for (const b of page.balls) circle(ctx, b, !b.full);
}

function circle(ctx, b, dashed) {
  if (dashed) ctx.setLineDash([2, 2]);
  ctx.beginPath();
  ctx.arc(b.x, b.y, b.r, 0, 2 * Math.PI);
  ctx.stroke();
  ctx.beginPath();
  ctx.moveTo(b.x - 2, b.y); ctx.lineTo(b.x + 2, b.y);
  ctx.moveTo(b.x, b.y - 2); ctx.lineTo(b.x, b.y + 2);
  ctx.stroke();
  if (dashed) ctx.setLineDash([]);
}

function framePoint(event) {
  const box = canvas.getBoundingClientRect();
  return {
    x: ((event.clientX - box.left) * canvas.width) / box.width,
    y: ((event.clientY - box.top) * canvas.height) / box.height,
  };
}

canvas.addEventListener("mousedown", (event) => {
  const p = framePoint(event);
  page.drag = p;
  page.balls = [{ x: p.x, y: p.y, r: 1, full: !$("partial").checked }];
  page.edited = true;
  draw();
});
canvas.addEventListener("mousemove", (event) => {
  if (!page.drag) return;
  const p = framePoint(event);
  page.balls[0].r = Math.max(1, Math.hypot(p.x - page.drag.x, p.y - page.drag.y));
  draw();
});
window.addEventListener("mouseup", () => {
  if (!page.drag) return;
  page.drag = null;
  showState();
});

function noBall() {
  page.balls = [];
  page.edited = true;
  $("partial").checked = false;
  showState();
  draw();
}

function setPartial(partial) {
  $("partial").checked = partial;
  for (const b of page.balls) b.full = !partial;
  page.edited = true;
  showState();
  draw();
}
$("partial").addEventListener("change", (event) => setPartial(event.target.checked));

async function save() {
  const label = {
    balls: page.balls.map((b) => ({ x: b.x, y: b.y, r: b.r, full: b.full !== false })),
    goals: [...page.goals],
  };
  const response = await fetch(`label/api/frame/${page.k}`, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(label),
  });
  const done = await answer(response);
  page.frames[page.k].labelled = true;
  say(`saved frame ${page.k + 1} (${done.labelled} labelled in ${done.file})`);
}

async function act(job) {
  try {
    await job();
  } catch (error) {
    say(String(error.message || error), true);
  }
}

async function saveAndNext() {
  await save();
  await go(page.k + 1);
}

$("previous").onclick = () => act(() => go(page.want - 1));
$("next").onclick = () => act(() => go(page.want + 1));
$("no-ball").onclick = noBall;
$("accept").onclick = () => act(saveAndNext);

document.addEventListener("keydown", (event) => {
  if (event.target.tagName === "INPUT" && event.key === " ") return;  // a checkbox's own space
  const key = event.key;
  if (key === "Enter" || key === " ") {
    event.preventDefault();
    act(saveAndNext);
  } else if (key === "ArrowRight" || key === "n") act(() => go(page.want + 1));
  else if (key === "ArrowLeft" || key === "p") act(() => go(page.want - 1));
  else if (key === "x") noBall();
  else if (key === "h") setPartial(!$("partial").checked);
  else if (key === "u") {
    const next = page.frames.findIndex((f, i) => i > page.k && !f.labelled);
    if (next >= 0) act(() => go(next));
  } else if (/^[1-9]$/.test(key) && Number(key) <= page.goalColours.length) {
    const box = document.querySelectorAll("#goals input")[Number(key) - 1];
    box.checked = !box.checked;
    box.dispatchEvent(new Event("change", { bubbles: true }));
  }
});

act(start);
