// pyxy studio: the page. Plain JavaScript, no build step, nothing fetched from elsewhere.
//
// Data flow:
//   WebSocket /ws?token=T
//     binary message: [u32 big-endian header length][JSON header][JPEG, or nothing: the same picture
//         as the last one]  -> draw the frame, then the
//         blocks (signature colours, labels, colour-code angles, tracking index/age and trails),
//         the block table, fps and pipeline time; then {"type": "ready"} (the server's flow control)
//     {"type": "state"}  -> slots, the selected slot's sliders and figures, the hue wheel, options, files
//     {"type": "reply"}, {"type": "error"}, {"type": "notice"} -> the notices under the view
//   the user's drags, clicks, sliders, fields and buttons -> JSON messages (see pyxy/studio/state.py)
// window.studio holds what the page last showed, for the browser tests.
"use strict";
(() => {
  const token = new URLSearchParams(location.search).get("token") || "";
  const $ = (id) => document.getElementById(id);
  const TRAIL = 30;
  const studio = (window.studio = {
    framesShown: 0, lastFrame: null, state: null, drawn: [], errors: [], replies: [], notices: [],
    connected: false, pageFps: 0, timing: { decode_ms: 0, draw_ms: 0, info_ms: 0 },
  });
  let ws = null;
  let nextId = 1;
  let bitmap = null;
  let header = null;
  let drag = null;
  const trails = new Map(); // tracking index -> {points: [[x, y], ...], seen: frame number}
  let lastPosition = 0;
  const shownTimes = [];
  let tableKey = "";

  // ------------------------------------------------------------------ connection

  function connect() {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    ws = new WebSocket(`${proto}//${location.host}/ws?token=${encodeURIComponent(token)}`);
    ws.binaryType = "arraybuffer";
    ws.onopen = () => { studio.connected = true; setStatus("connected", "ok"); };
    ws.onclose = () => {
      studio.connected = false;
      setStatus("disconnected: retrying\u2026", "bad");
      setTimeout(connect, 1000);
    };
    ws.onmessage = (event) => {
      if (typeof event.data === "string") onText(JSON.parse(event.data));
      else onFrame(event.data);
    };
  }

  function send(message) {
    if (!ws || ws.readyState !== WebSocket.OPEN) return null;
    message.id = nextId++;
    ws.send(JSON.stringify(message));
    return message.id;
  }

  // Sliders fire many input events: send the latest of each kind at most every 40 ms.
  const pending = new Map();
  function sendSoon(key, message) {
    const waiting = pending.has(key);
    pending.set(key, message);
    if (!waiting) setTimeout(() => { const m = pending.get(key); pending.delete(key); send(m); }, 40);
  }

  function setStatus(text, kind) { const el = $("connection"); el.textContent = text; el.className = `status ${kind}`; }

  function notice(text, level) {
    studio.notices.push({ text, level });
    const box = $("notices");
    const line = document.createElement("div");
    line.className = level || "info";
    line.textContent = `${new Date().toLocaleTimeString()}  ${text}`;
    box.prepend(line);
    while (box.children.length > 8) box.lastChild.remove();
  }

  // ------------------------------------------------------------------ frames

  function onFrame(buffer) {
    const length = new DataView(buffer).getUint32(0);
    const head = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, length)));
    const arrived = performance.now();
    // No picture after the header: the same picture as the last one (a still image).
    const picture = buffer.byteLength > 4 + length
      ? createImageBitmap(new Blob([new Uint8Array(buffer, 4 + length)], { type: "image/jpeg" }))
      : Promise.resolve(null);
    picture.then((bmp) => {
      if (bmp) {
        if (bitmap) bitmap.close();
        bitmap = bmp;
      }
      if (!bitmap) { send({ type: "ready" }); return; }
      header = head;
      const decoded = performance.now();
      draw();
      const drawn = performance.now();
      studio.framesShown += 1;
      studio.lastFrame = head;
      const now = performance.now();
      shownTimes.push(now);
      while (shownTimes.length && shownTimes[0] < now - 2000) shownTimes.shift();
      studio.pageFps = shownTimes.length > 1 ? (shownTimes.length - 1) * 1000 / (now - shownTimes[0]) : 0;
      frameInfo(head);
      const t = studio.timing;
      t.decode_ms = 0.9 * t.decode_ms + 0.1 * (decoded - arrived);
      t.draw_ms = 0.9 * t.draw_ms + 0.1 * (drawn - decoded);
      t.info_ms = 0.9 * t.info_ms + 0.1 * (performance.now() - drawn);
      send({ type: "ready" });
    }).catch(() => send({ type: "ready" }));
  }

  function frameInfo(head) {
    $("fps").textContent = `${studio.pageFps.toFixed(1)} fps shown (server ${head.fps.toFixed(1)} fps)`;
    const ms = head.pipeline_us / 1000;
    const track = head.tracking_us / 1000;
    $("pipeline-time").textContent = `pipeline ${ms < 10 ? ms.toFixed(2) : ms.toFixed(1)} ms of Pixy's 20 ms` +
      (head.tracking_us ? `, tracking ${track.toFixed(2)} ms` : "");
    const bar = $("budget-bar");
    bar.style.width = `${Math.min(100, ms / 20 * 100)}%`;
    bar.style.background = ms > 20 ? "var(--bad)" : "var(--ok)";
    const src = head.source;
    if (src.kind === "video") $("position").textContent = `frame ${src.position}${src.count ? " / " + src.count : ""}${src.playing ? "" : " (paused)"}`;
    else if (src.kind === "camera") $("position").textContent = src.lost ? "camera lost: retrying" : "live";
    else $("position").textContent = "still image";
    $("selected-share").textContent = head.selected_share === null ? "" : `slot ${head.selected} accepts ${(head.selected_share * 100).toFixed(1)} % of the frame`;
    blockTable(head.blocks);
  }

  function draw() {
    const canvas = $("frame");
    const ctx = canvas.getContext("2d");
    if (canvas.width !== header.width || canvas.height !== header.height) {
      canvas.width = header.width;
      canvas.height = header.height;
    }
    ctx.drawImage(bitmap, 0, 0, canvas.width, canvas.height);
    const scale = Math.max(1, Math.round(Math.min(canvas.width, canvas.height) / 400));
    const blocks = header.blocks;
    // Trails: the last TRAIL centres of each tracked object, under the boxes.
    if (header.source.position < lastPosition) trails.clear(); // the video started again
    lastPosition = header.source.position;
    for (const b of blocks) {
      if (b.index === null) continue;
      const trail = (b.age > 1 && trails.get(b.index)) || { points: [], seen: 0 }; // age 1: a new object
      trail.points.push([b.x, b.y]);
      if (trail.points.length > TRAIL) trail.points.shift();
      trail.seen = header.n;
      trail.colour = b.colour;
      trails.set(b.index, trail);
    }
    for (const [index, trail] of trails) {
      if (header.n - trail.seen > TRAIL) { trails.delete(index); continue; }
      if (trail.points.length < 2) continue;
      ctx.beginPath();
      trail.points.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
      ctx.lineWidth = 2 * scale;
      ctx.strokeStyle = trail.colour;
      ctx.stroke();
    }
    studio.drawn = [];
    ctx.font = `${11 * scale}px sans-serif`;
    ctx.textBaseline = "bottom";
    for (let i = blocks.length - 1; i >= 0; i -= 1) { // the largest last, on top
      const b = blocks[i];
      ctx.lineWidth = 4 * scale;
      ctx.strokeStyle = "#000";
      ctx.strokeRect(b.left, b.top, b.width, b.height);
      ctx.lineWidth = 2 * scale;
      ctx.strokeStyle = b.colour;
      ctx.strokeRect(b.left, b.top, b.width, b.height);
      let text = `${i + 1} ${b.label}`;
      if (b.index !== null) text += ` #${b.index} age ${b.age}`;
      const tw = ctx.measureText(text).width + 4;
      const th = 13 * scale;
      const x = Math.min(Math.max(b.left, 0), Math.max(canvas.width - tw, 0));
      const y = b.top - th >= 0 ? b.top : b.top + th;
      ctx.fillStyle = b.colour;
      ctx.fillRect(x, y - th, tw, th);
      ctx.fillStyle = luminance(b.colour) > 140 ? "#000" : "#fff";
      ctx.fillText(text, x + 2, y - 1);
      studio.drawn.push({ signature: b.signature, left: b.left, top: b.top, width: b.width, height: b.height, colour: b.colour, label: text });
    }
    if (drag) {
      ctx.setLineDash([6, 4]);
      ctx.lineWidth = 2;
      ctx.strokeStyle = "#fff";
      const [x, y, w, h] = dragBox();
      ctx.strokeRect(x, y, w, h);
      ctx.setLineDash([]);
    }
  }

  function luminance(hex) {
    const n = parseInt(hex.slice(1), 16);
    return 0.299 * (n >> 16) + 0.587 * ((n >> 8) & 255) + 0.114 * (n & 255);
  }

  function blockTable(blocks) {
    const key = JSON.stringify(blocks.slice(0, 20).map((b) => [b.signature, b.label, b.x, b.y, b.width, b.height, b.angle, b.area, b.index, b.age]));
    if (key === tableKey) return;
    tableKey = key;
    const body = document.querySelector("#blocks tbody");
    const rows = blocks.slice(0, 20).map((b, i) => {
      const tr = document.createElement("tr");
      const sig = b.color_code ? `${b.signature} (${b.octal})` : String(b.signature);
      const cells = [i + 1, sig, b.label, b.x, b.y, b.width, b.height, b.angle, b.area, b.index ?? "", b.age ?? ""];
      cells.forEach((value, k) => {
        const td = document.createElement("td");
        if (k === 2) {
          td.className = "label";
          const sw = document.createElement("span");
          sw.className = "swatch";
          sw.style.background = b.colour;
          td.append(sw);
        }
        td.append(String(value));
        tr.append(td);
      });
      return tr;
    });
    body.replaceChildren(...rows);
    $("block-count").textContent = `${blocks.length} block${blocks.length === 1 ? "" : "s"}${blocks.length > 20 ? " (the 20 largest listed)" : ""}`;
  }

  // ------------------------------------------------------------------ teaching by drag or click

  function framePoint(event) {
    const canvas = $("frame");
    const rect = canvas.getBoundingClientRect();
    const x = (event.clientX - rect.left) * canvas.width / rect.width;
    const y = (event.clientY - rect.top) * canvas.height / rect.height;
    return [Math.max(0, Math.min(canvas.width - 1, Math.round(x))), Math.max(0, Math.min(canvas.height - 1, Math.round(y)))];
  }

  function dragBox() {
    const x = Math.min(drag.x0, drag.x1);
    const y = Math.min(drag.y0, drag.y1);
    return [x, y, Math.abs(drag.x1 - drag.x0) + 1, Math.abs(drag.y1 - drag.y0) + 1];
  }

  function setupCanvas() {
    const canvas = $("frame");
    canvas.addEventListener("pointerdown", (event) => {
      if (!header) return;
      const [x, y] = framePoint(event);
      drag = { x0: x, y0: y, x1: x, y1: y, frame: header.n };
      canvas.setPointerCapture(event.pointerId);
      event.preventDefault();
    });
    canvas.addEventListener("pointermove", (event) => {
      if (!drag) return;
      [drag.x1, drag.y1] = framePoint(event);
      if (bitmap) draw();
    });
    const finish = (event) => {
      if (!drag) return;
      [drag.x1, drag.y1] = framePoint(event);
      const [x, y, w, h] = dragBox();
      const slot = studio.state ? studio.state.selected : 1;
      if (w >= 4 && h >= 4) send({ type: "teach", slot, roi: [x, y, w, h], frame: drag.frame });
      else send({ type: "teach", slot, point: [drag.x0, drag.y0], frame: drag.frame });
      drag = null;
      notice(`teaching slot ${slot}\u2026`, "info");
    };
    canvas.addEventListener("pointerup", finish);
    canvas.addEventListener("pointercancel", () => { drag = null; });
  }

  // ------------------------------------------------------------------ replies and state

  function onText(message) {
    if (message.type === "state") { studio.state = message; render(message); return; }
    if (message.type === "reply") {
      studio.replies.push(message);
      if (message.request === "teach") notice(`slot taught (${message.colour}): ${message.summary}`, "ok");
      if (message.request === "save") notice(`saved ${message.saved} (${message.format})`, "ok");
      if (message.request === "load") notice(`loaded ${message.loaded}: slots ${message.slots.join(", ")}`, "ok");
      if (message.request === "undo") notice(`undid: ${message.undone}`, "ok");
      for (const note of message.notes || []) notice(note, "warning");
      return;
    }
    if (message.type === "error") { studio.errors.push(message); notice(message.message, "error"); return; }
    if (message.type === "notice") notice(message.message, message.level);
  }

  function setValue(id, value) {
    const el = $(id);
    if (document.activeElement === el && el.type !== "range" && el.type !== "checkbox") return; // the user is typing
    if (el.type === "checkbox") el.checked = Boolean(value);
    else el.value = value;
    const out = $(`${id}-out`);
    if (out) out.textContent = el.value;
  }

  function render(state) {
    const src = state.source;
    $("source-name").textContent = `${src.name} (${src.kind}, ${src.width}x${src.height})`;
    for (const id of ["play", "pause", "step"]) $(id).hidden = src.kind === "image";
    // Slots.
    const list = $("slots");
    const buttons = state.slots.map((s) => {
      const b = document.createElement("button");
      b.type = "button";
      b.id = `slot-${s.slot}`;
      b.className = [s.set ? "" : "empty", s.slot === state.selected ? "selected" : "", s.set && !s.enabled ? "disabled" : ""].join(" ");
      const sw = document.createElement("span");
      sw.className = "swatch";
      sw.style.background = s.set ? s.colour : "transparent";
      b.append(sw, `${s.slot}  ${s.set ? (s.label || `sig${s.slot}`) + (s.color_code ? "  (colour code)" : "") : "empty"}`);
      b.addEventListener("click", () => send({ type: "select", slot: s.slot }));
      return b;
    });
    list.replaceChildren(...buttons);
    // The selected slot.
    const slot = state.slots[state.selected - 1];
    $("editor-title").textContent = `slot ${slot.slot}${slot.set ? "" : " (empty: drag a box on the view to teach it)"}`;
    for (const id of ["label", "color-code", "enabled", "range", "hue-lo", "hue-hi", "sat-lo", "sat-hi", "val-lo", "val-hi", "clear"]) $(id).disabled = !slot.set;
    $("undo").disabled = state.undo_depth === 0;
    $("undo").title = state.undo.length ? `undo ${state.undo[0]} (Ctrl+Z)` : "nothing to undo";
    if (slot.set) {
      setValue("label", slot.label);
      setValue("color-code", slot.color_code);
      setValue("enabled", slot.enabled);
      setValue("range", slot.range);
      setValue("hue-lo", slot.hue[0]); setValue("hue-hi", slot.hue[1]);
      setValue("sat-lo", slot.saturation[0]); setValue("sat-hi", slot.saturation[1]);
      setValue("val-lo", slot.value[0]); setValue("val-hi", slot.value[1]);
    }
    const taught = slot.set ? slot.taught : null;
    $("region-share").textContent = taught ? `${(taught.region_share * 100).toFixed(0)} %` : "\u2013";
    $("rest-share").textContent = taught ? `${(taught.rest_share * 100).toFixed(1)} %` : "\u2013";
    $("rest-name").textContent = taught && taught.negatives === "outside object" ? "the image outside the object" : "the rest of the image";
    $("largest").textContent = taught && taught.largest_block_ratio !== null ? `${taught.largest_block_ratio.toFixed(2)}x` : "\u2013";
    $("summary").textContent = taught ? taught.summary + (taught.tuned ? " (tuned: recomputed on the frame it was taught from)" : "") : slot.set ? "not taught in this studio: teach it to see the figures" : "";
    $("notes").replaceChildren(...(taught ? taught.notes : []).map((n) => { const li = document.createElement("li"); li.textContent = n; return li; }));
    // Pipeline options.
    const o = state.options;
    setValue("min-area", o.min_area); setValue("min-run", o.min_run); setValue("max-blocks", o.max_blocks);
    setValue("color-codes", o.color_codes); setValue("rules", o.rules); setValue("tracking", o.tracking);
    setValue("overlay", o.overlay);
    // Files.
    if (!$("path").value) $("path").value = state.file;
    $("files").replaceChildren(...state.files.map((f) => { const opt = document.createElement("option"); opt.value = f; return opt; }));
    $("download-json").href = `download?token=${encodeURIComponent(token)}&format=json`;
    $("download-prm").href = `download?token=${encodeURIComponent(token)}&format=prm`;
    $("file-status").textContent = state.pages > 1 ? `${state.pages} pages open` : "";
    drawWheel(state, slot);
  }

  // ------------------------------------------------------------------ the hue wheel

  function hsvToRgb(h, s, v) { // h, s, v in 0..1
    const i = Math.floor(h * 6) % 6, f = h * 6 - Math.floor(h * 6);
    const p = v * (1 - s), q = v * (1 - f * s), t = v * (1 - (1 - f) * s);
    const [r, g, b] = [[v, t, p], [q, v, p], [p, v, t], [p, q, v], [t, p, v], [v, p, q]][i];
    return `rgb(${Math.round(r * 255)},${Math.round(g * 255)},${Math.round(b * 255)})`;
  }

  function sector(ctx, cx, cy, r0, r1, a0, a1) { // angles in hue levels 0..256, counter-clockwise from the right
    const k = -2 * Math.PI / 256;
    ctx.beginPath();
    ctx.arc(cx, cy, r1, a0 * k, a1 * k, true);
    ctx.arc(cx, cy, r0, a1 * k, a0 * k, false);
    ctx.closePath();
  }

  function drawWheel(state, slot) {
    const canvas = $("wheel");
    const ctx = canvas.getContext("2d");
    const W = canvas.width, cx = W / 2, cy = W / 2, R = W / 2 - 8;
    ctx.clearRect(0, 0, W, W);
    ctx.fillStyle = "#111";
    ctx.beginPath(); ctx.arc(cx, cy, R, 0, 2 * Math.PI); ctx.fill();
    const [hb, sb] = state.wheel.bins;
    const density = (hist, paint) => {
      if (!hist) return;
      let max = 0;
      for (const row of hist) for (const c of row) max = Math.max(max, c);
      if (!max) return;
      for (let h = 0; h < hb; h += 1) {
        for (let s = 0; s < sb; s += 1) {
          const c = hist[h][s];
          if (!c) continue;
          paint(h, s, Math.log1p(c) / Math.log1p(max));
        }
      }
    };
    density(state.wheel.frame, (h, s, a) => {
      ctx.globalAlpha = 0.15 + 0.85 * a;
      ctx.fillStyle = hsvToRgb((h + 0.5) / hb, (s + 0.5) / sb, 1);
      sector(ctx, cx, cy, s / sb * R, (s + 1) / sb * R, h * 256 / hb, (h + 1) * 256 / hb);
      ctx.fill();
    });
    ctx.globalAlpha = 1;
    density(state.wheel.region, (h, s, a) => {
      ctx.fillStyle = `rgba(255,255,255,${0.3 + 0.7 * a})`;
      const r = ((s + 0.5) / sb) * R, ang = (-2 * Math.PI * (h + 0.5)) / hb;
      ctx.beginPath(); ctx.arc(cx + r * Math.cos(ang), cy + r * Math.sin(ang), 2, 0, 2 * Math.PI); ctx.fill();
    });
    if (slot.set) {
      const [h0, h1] = slot.effective.hue, [s0, s1] = slot.effective.saturation;
      const end = h1 >= h0 ? h1 + 1 : h1 + 257;
      sector(ctx, cx, cy, s0 / 255 * R, (s1 + 1) / 256 * R, h0, end);
      ctx.lineWidth = 4; ctx.strokeStyle = "#000"; ctx.stroke();
      ctx.lineWidth = 2; ctx.strokeStyle = "#fff"; ctx.stroke();
      const [v0, v1] = slot.effective.value;
      $("wheel-caption").textContent = `box: hue ${h0}..${h1}${h0 > h1 ? " (wraps through 0)" : ""}, saturation ${s0}..${s1}, value ${v0}..${v1} (range applied); white dots: the taught region`;
    } else {
      $("wheel-caption").textContent = "the frame's colours: hue around the circle, saturation from the centre";
    }
  }

  // ------------------------------------------------------------------ controls

  function selected() { return studio.state ? studio.state.selected : 1; }

  function setupControls() {
    const bind = (id, event, make, soon) => $(id).addEventListener(event, () => {
      const el = $(id);
      const out = $(`${id}-out`);
      if (out) out.textContent = el.value;
      const message = make(el);
      if (message) (soon ? sendSoon(id, message) : send(message));
    });
    const num = (id) => Number($(id).value);
    bind("label", "change", (el) => ({ type: "signature", slot: selected(), label: el.value }));
    bind("color-code", "change", (el) => ({ type: "signature", slot: selected(), color_code: el.checked }));
    bind("enabled", "change", (el) => ({ type: "signature", slot: selected(), enabled: el.checked }));
    bind("range", "input", (el) => ({ type: "signature", slot: selected(), range: Number(el.value) }), true);
    bind("hue-lo", "input", () => ({ type: "signature", slot: selected(), hue: [num("hue-lo"), num("hue-hi")] }), true);
    bind("hue-hi", "input", () => ({ type: "signature", slot: selected(), hue: [num("hue-lo"), num("hue-hi")] }), true);
    for (const [name, field] of [["sat", "saturation"], ["val", "value"]]) {
      const pair = (moved) => {
        let lo = num(`${name}-lo`), hi = num(`${name}-hi`);
        if (lo > hi) { if (moved === "lo") hi = lo; else lo = hi; setValue(`${name}-lo`, lo); setValue(`${name}-hi`, hi); }
        return { type: "signature", slot: selected(), [field]: [lo, hi] };
      };
      bind(`${name}-lo`, "input", () => pair("lo"), true);
      bind(`${name}-hi`, "input", () => pair("hi"), true);
    }
    bind("min-area", "input", (el) => ({ type: "options", min_area: Number(el.value) }), true);
    bind("min-run", "input", (el) => ({ type: "options", min_run: Number(el.value) }), true);
    bind("max-blocks", "input", (el) => ({ type: "options", max_blocks: Number(el.value) }), true);
    bind("color-codes", "change", (el) => ({ type: "options", color_codes: el.value }));
    bind("rules", "change", (el) => ({ type: "options", rules: el.value }));
    bind("tracking", "change", (el) => ({ type: "options", tracking: el.checked }));
    bind("overlay", "change", (el) => ({ type: "options", overlay: el.checked }));
    $("clear").addEventListener("click", () => send({ type: "clear", slot: selected() }));
    $("undo").addEventListener("click", () => send({ type: "undo" }));
    $("save").addEventListener("click", () => send({ type: "save", path: $("path").value.trim() }));
    $("load").addEventListener("click", () => send({ type: "load", path: $("path").value.trim() }));
    for (const action of ["play", "pause", "step"]) $(action).addEventListener("click", () => send({ type: "source", action }));
    document.addEventListener("keydown", (event) => {
      if ((event.ctrlKey || event.metaKey) && event.key === "z" && document.activeElement.type !== "text") {
        send({ type: "undo" });
        event.preventDefault();
      }
    });
  }

  setupCanvas();
  setupControls();
  connect();
})();
