// The page of `rgb2dmp annotate` (diagrams/annotate/server.py): the person draws a path on the
// current scene's image with a mouse, a pen or a finger (pointer events), and submits it.
// A path is the strokes in the order drawn (lifting the pen and drawing on continues it), in
// image pixels: x right, y down, pixel (u, v) covering [u, u + 1) x [v, v + 1). The server
// checks everything; its one-line messages are shown under the buttons. The wording of each
// task (the instructions, the outcome in words) comes from the server's state and outcomes.
// Each POST carries the run's token, which the server wrote into the page, in the
// X-Annotate-Token header, and a JSON body: the server refuses a POST without them.
"use strict";

const token = document.querySelector('meta[name="csrf-token"]').content;

const canvas = document.getElementById("canvas");
const pen = canvas.getContext("2d");
const ui = {};
for (const id of ["progress", "scene-label", "target", "help", "undo", "clear", "submit", "skip",
  "message", "outcome", "outcome-text", "outcome-image", "recording-link", "drawing", "done",
  "done-text"]) {
  ui[id] = document.getElementById(id);
}

let state = null; // the server's /api/state
let sceneImage = null; // the current scene's image, loaded
let strokes = []; // [[[x, y], ...], ...], image pixels
let active = null; // {id, points}: the stroke being drawn
let busy = false;

function showMessage(text, isError) {
  ui.message.textContent = text;
  ui.message.className = isError ? "error" : "";
}

function imagePoint(event) {
  const rect = canvas.getBoundingClientRect();
  return [
    (event.clientX - rect.left) * canvas.width / rect.width,
    (event.clientY - rect.top) * canvas.height / rect.height,
  ];
}

function addPoint(event) {
  const [x, y] = imagePoint(event);
  if (x < 0 || y < 0 || x > canvas.width || y > canvas.height) {
    return; // off the image: the stroke goes on where the pointer comes back
  }
  const point = [Math.round(x * 100) / 100, Math.round(y * 100) / 100];
  const last = active.points[active.points.length - 1];
  if (!last || last[0] !== point[0] || last[1] !== point[1]) {
    active.points.push(point);
  }
}

function redraw() {
  pen.clearRect(0, 0, canvas.width, canvas.height);
  if (sceneImage) {
    pen.drawImage(sceneImage, 0, 0, canvas.width, canvas.height);
  }
  const path = strokes.flat();
  if (!path.length) {
    return;
  }
  pen.lineWidth = 3;
  pen.lineJoin = "round";
  pen.lineCap = "round";
  pen.strokeStyle = "rgba(230, 20, 20, 0.9)";
  pen.beginPath();
  pen.moveTo(path[0][0], path[0][1]);
  for (const [x, y] of path.slice(1)) {
    pen.lineTo(x, y);
  }
  pen.stroke();
  pen.strokeStyle = "rgb(0, 170, 0)";
  pen.beginPath();
  pen.arc(path[0][0], path[0][1], 6, 0, 2 * Math.PI);
  pen.stroke();
  if (state && state.mode === "grasp") {
    drawYawArrow(path[0], path[path.length - 1]);
  }
}

// A grasp's gripper keeps one yaw, the direction from the path's start to its end: an arrow
// at the end shows it.
function drawYawArrow(start, end) {
  const dx = end[0] - start[0];
  const dy = end[1] - start[1];
  const length = Math.hypot(dx, dy);
  if (length < 1) {
    return;
  }
  const [ux, uy] = [dx / length, dy / length];
  const [tipX, tipY] = [end[0] + 14 * ux, end[1] + 14 * uy];
  pen.strokeStyle = "rgb(20, 90, 230)";
  pen.lineWidth = 3;
  pen.beginPath();
  pen.moveTo(end[0], end[1]);
  pen.lineTo(tipX, tipY);
  for (const side of [-1, 1]) {
    pen.moveTo(tipX, tipY);
    pen.lineTo(tipX - 10 * ux - side * 6 * uy, tipY - 10 * uy + side * 6 * ux);
  }
  pen.stroke();
}

function updateButtons() {
  const scene = state && state.scene;
  ui.undo.disabled = busy || !strokes.length;
  ui.clear.disabled = busy || !strokes.length;
  ui.submit.disabled = busy || !scene;
  ui.skip.disabled = busy || !scene;
  document.body.classList.toggle("busy", busy);
}

async function call(url, body) {
  let response;
  let reply;
  try {
    response = await fetch(url, body === undefined ? {} : {
      method: "POST",
      headers: {"Content-Type": "application/json", "X-Annotate-Token": token},
      body: JSON.stringify(body),
    });
    reply = await response.json();
  } catch (error) {
    showMessage(`The server did not answer (${error.message}); is it still running?`, true);
    return null;
  }
  if (!response.ok) {
    showMessage(reply.error || `The server answered ${response.status}.`, true);
    return null;
  }
  return reply;
}

function tries(n) {
  return n === 1 ? "1 try" : `${n} tries`;
}

function progressText(progress) {
  const kept = state.kept ? `stored (${state.kept})` : "stored";
  let text = `Scenes: ${progress.stored} ${kept}, ${progress.skipped} skipped, ` +
    `${progress.left} left of ${progress.total}`;
  if (state.kept) {
    text += `; ${tries(progress.tries)} in all`;
  }
  return `${text}. Storing into ${state.out}/${state.split}.`;
}

function loadImage(scene) {
  sceneImage = null;
  redraw();
  const image = new Image();
  image.onload = () => {
    if (state.scene && state.scene.name === scene.name) {
      sceneImage = image;
      redraw();
      canvas.dataset.scene = scene.name; // the image shown is this scene's
    }
  };
  image.onerror = async () => {
    const reply = await call(scene.image_url);
    if (reply) {
      showMessage("The scene's image did not load; reload the page.", true);
    }
  };
  image.src = `${scene.image_url}?scene=${encodeURIComponent(scene.name)}`;
}

function applyState(next) {
  const previous = state && state.scene ? state.scene.name : null;
  state = next;
  ui.progress.textContent = progressText(next.progress);
  const scene = next.scene;
  if (!scene) {
    ui.drawing.hidden = true;
    ui.done.hidden = false;
    ui["done-text"].textContent = `${next.progress.stored} stored, ${next.progress.skipped} ` +
      "skipped. You may close this tab.";
    updateButtons();
    return;
  }
  const sofar = next.kept ? ` (${tries(scene.tries)} so far)` : "";
  ui["scene-label"].textContent =
    `${scene.label}: ${scene.index + 1} of ${next.progress.total}${sofar}`;
  ui.target.hidden = !scene.target;
  ui.target.textContent = scene.target ? `Target: the ${scene.target}` : "";
  ui.help.textContent = scene.help;
  if (scene.name !== previous) {
    strokes = [];
    delete canvas.dataset.scene;
    loadImage(scene);
  }
  updateButtons();
}

function showOutcome(outcome) {
  ui.outcome.hidden = false;
  const text = ui["outcome-text"];
  const image = ui["outcome-image"];
  const link = ui["recording-link"];
  image.hidden = true;
  link.hidden = true;
  if (outcome.skipped) {
    text.textContent = `${outcome.label}: skipped.`;
    text.className = "";
    return;
  }
  if (outcome.result === undefined) {
    text.textContent = `${outcome.label}: stored as ${outcome.stored_as}.`;
    text.className = "success";
    return;
  }
  const tried = `${outcome.label}, try ${outcome.try}: ${outcome.result}`;
  if (outcome.success) {
    text.textContent = `${tried}; stored as ${outcome.stored_as}. On to the next scene.`;
    text.className = "success";
  } else {
    text.textContent = `${tried}; draw again.`;
    text.className = "failure";
  }
  image.src = outcome.after_url;
  image.hidden = false;
  link.href = outcome.recording_url;
  link.hidden = false;
}

async function send(url, body, doing) {
  busy = true;
  updateButtons();
  const start = Date.now();
  showMessage(doing, false);
  const ticker = setInterval(() => {
    showMessage(`${doing} ${Math.round((Date.now() - start) / 1000)} s`, false);
  }, 1000);
  const reply = await call(url, body);
  clearInterval(ticker);
  busy = false;
  if (reply) {
    showMessage("", false);
    showOutcome(reply.outcome);
    if (!reply.outcome.success) {
      strokes = [];
      redraw();
    }
    applyState(reply.state);
  }
  updateButtons();
}

canvas.addEventListener("pointerdown", (event) => {
  if (busy || !state || !state.scene || event.button !== 0) {
    return;
  }
  event.preventDefault();
  canvas.setPointerCapture(event.pointerId);
  active = {id: event.pointerId, points: []};
  strokes.push(active.points);
  addPoint(event);
  redraw();
  updateButtons();
});

canvas.addEventListener("pointermove", (event) => {
  if (!active || event.pointerId !== active.id) {
    return;
  }
  const events = event.getCoalescedEvents ? event.getCoalescedEvents() : [];
  for (const each of events.length ? events : [event]) {
    addPoint(each);
  }
  redraw();
});

function endStroke(event) {
  if (!active || event.pointerId !== active.id) {
    return;
  }
  if (!active.points.length) {
    strokes.pop();
  }
  active = null;
  redraw();
  updateButtons();
}
canvas.addEventListener("pointerup", endStroke);
canvas.addEventListener("pointercancel", endStroke);

ui.undo.addEventListener("click", () => {
  strokes.pop();
  redraw();
  updateButtons();
});
ui.clear.addEventListener("click", () => {
  strokes = [];
  redraw();
  updateButtons();
});
ui.submit.addEventListener("click", () => {
  const doing = state.kept
    ? "Executing the path in the simulated station\u2026"
    : "Storing\u2026";
  send("/api/submit", {scene: state.scene.name, path: strokes.flat()}, doing);
});
ui.skip.addEventListener("click", () => {
  send("/api/skip", {scene: state.scene.name}, "Skipping\u2026");
});
document.addEventListener("keydown", (event) => {
  if ((event.ctrlKey || event.metaKey) && event.key === "z" && !busy) {
    event.preventDefault();
    ui.undo.click();
  }
});

(async () => {
  const reply = await call("/api/state");
  if (reply) {
    applyState(reply);
  }
})();
