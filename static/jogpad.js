// EMMA station: the jog pad. Servo jogging of the gripper (robotic mode) with the keyboard,
// a gamepad (or a 3-D mouse the browser sees as one: the Gamepad API) and press-and-hold
// buttons. It streams the TCP velocity over one websocket, /api/v1/servo?page=<EMMA_PAGE>,
// while an input is held (the dead-man: a held key, button, or the gamepad's shoulder
// button), and zeros once when let go; the station holds each command for 0.2 s only, so
// a frozen or closed page stops the arm too. The station checks every message: the page
// must hold control (the Control panel), the user must be an operator.
(() => {
  if (window.location.pathname !== "/" || !window.EMMA_PAGE) return;

  const SPEEDS = { fine: 0.05, normal: 0.25, fast: 0.75 }; // ft/s, capped by the station
  const GRIPPER_DEG_S = 15;
  const SEND_MS = 40; // 25 commands a second while held (the dead-man is 200 ms)
  const DEADZONE = 0.12;
  // Keys held for +/- along the frame's axes and the jaws; 1, 2, 3 pick the speed.
  const KEYS = {
    KeyW: [0, +1], KeyS: [0, -1], // x (tank), radial (cylindrical), tool x
    KeyA: [1, +1], KeyD: [1, -1], // y, around the mast, tool y
    KeyR: [2, +1], KeyF: [2, -1], // z: up, down; tool z (along the gripper)
    KeyE: [3, +1], KeyQ: [3, -1], // the jaws: open, close
  };
  const AXIS_NAMES = {
    tank: ["+X", "-X", "+Y", "-Y", "Up", "Down"],
    cylindrical: ["Out", "In", "Around +", "Around -", "Up", "Down"],
    tool: ["+Xt", "-Xt", "+Yt", "-Yt", "+Zt", "-Zt"],
  };

  const held = new Map(); // source -> [axis, sign]
  let speed = "normal";
  let frame = "tank";
  let keyboard = false;
  let pad = [0, 0, 0, 0]; // the gamepad's rates (fractions), while its dead-man is held
  let padHeld = false;
  let wasMoving = false;
  let socket = null;
  let lastReply = null;
  let retryMs = 2000;

  const el = (tag, attrs = {}, text = "") => {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
    if (text) node.textContent = text;
    return node;
  };

  // ------------------------------------------------------------------ the panel
  const box = el("div", { id: "emma-jogpad", role: "group", "aria-label": "Jog pad" });
  box.style.cssText =
    "position:fixed;left:12px;bottom:12px;z-index:1000;background:rgba(255,255,255,0.95);" +
    "border:1px solid #bbb;border-radius:8px;padding:8px 10px;font:12px sans-serif;" +
    "color:#222;width:230px;box-shadow:0 2px 6px rgba(0,0,0,0.2);user-select:none";
  const title = el("div", {}, "");
  title.style.cssText = "display:flex;justify-content:space-between;font-weight:bold;margin-bottom:4px";
  const titleText = el("span", {}, "Jog pad (robotic mode)");
  const fold = el("button", { type: "button", "aria-label": "Fold the jog pad" }, "–");
  title.append(titleText, fold);
  const body = el("div");
  const row = () => {
    const r = el("div");
    r.style.cssText = "display:flex;gap:4px;align-items:center;margin:3px 0;flex-wrap:wrap";
    return r;
  };
  const frameRow = row();
  const frameSelect = el("select", { "aria-label": "Jog frame" });
  for (const [value, label] of [["tank", "tank x y z"], ["cylindrical", "round the mast"], ["tool", "gripper (tool)"]]) {
    frameSelect.append(el("option", { value }, label));
  }
  frameRow.append(el("span", {}, "Frame"), frameSelect);
  const speedRow = row();
  speedRow.append(el("span", {}, "Speed"));
  const speedButtons = {};
  for (const name of Object.keys(SPEEDS)) {
    const b = el("button", { type: "button", "aria-pressed": String(name === speed) }, name);
    b.addEventListener("click", () => setSpeed(name));
    speedButtons[name] = b;
    speedRow.append(b);
  }
  const grid = el("div");
  grid.style.cssText = "display:grid;grid-template-columns:repeat(3,1fr);gap:3px;margin:4px 0";
  const holdButtons = [];
  const holdButton = (axis, sign, label) => {
    const b = el("button", { type: "button", "data-emma-jog": `${axis}${sign > 0 ? "+" : "-"}` }, label);
    b.style.cssText = "padding:3px 2px;touch-action:none";
    const key = `button:${axis}:${sign}`;
    const press = (event) => {
      event.preventDefault();
      b.setPointerCapture?.(event.pointerId);
      held.set(key, [axis, sign]);
      tick();
    };
    const release = () => {
      held.delete(key);
      tick();
    };
    b.addEventListener("pointerdown", press);
    for (const name of ["pointerup", "pointercancel", "lostpointercapture"]) {
      b.addEventListener(name, release);
    }
    holdButtons.push([b, axis, sign]);
    return b;
  };
  grid.append(
    holdButton(2, +1, "Up"), holdButton(0, +1, "+X"), holdButton(3, +1, "Open"),
    holdButton(1, +1, "+Y"), el("span"), holdButton(1, -1, "-Y"),
    holdButton(2, -1, "Down"), holdButton(0, -1, "-X"), holdButton(3, -1, "Close"),
  );
  const keyRow = row();
  const keyBox = el("input", { type: "checkbox", id: "emma-jog-keys", "aria-label": "Keyboard jogging" });
  const keyLabel = el("label", { for: "emma-jog-keys" }, "Keys: W/S A/D R/F, Q/E jaws, 1-3");
  keyLabel.title = "W/S: +x/-x (out/in), A/D: +y/-y (around), R/F: up/down, E/Q: open/close the jaws, 1/2/3: fine/normal/fast; held keys jog, letting go stops";
  keyRow.append(keyBox, keyLabel);
  const keyHint = el("div", { "data-emma-jog-keyhint": "" }, "");
  keyHint.style.color = "#b60";
  const rates = el("div", { "data-emma-jog-rates": "" }, "commanded 0.00 0.00 0.00 ft/s");
  const live = el("div", { "data-emma-jog-live": "" }, "TCP at rest");
  const status = el("div", { "data-emma-jog-status": "" }, "connecting…");
  status.style.cssText = "color:#555;min-height:2.4em";
  const device = el("div", { "data-emma-jog-device": "" }, "gamepad: none (hold LB or RB to jog)");
  device.style.color = "#555";
  body.append(frameRow, speedRow, grid, keyRow, keyHint, rates, live, device, status);
  box.append(title, body);
  fold.addEventListener("click", () => {
    const hidden = body.style.display === "none";
    body.style.display = hidden ? "" : "none";
    fold.textContent = hidden ? "–" : "+";
  });
  frameSelect.addEventListener("change", () => {
    letGo();
    frame = frameSelect.value;
    for (const [b, axis, sign] of holdButtons) {
      if (axis < 3) b.textContent = AXIS_NAMES[frame][axis * 2 + (sign > 0 ? 0 : 1)];
    }
  });
  keyBox.addEventListener("change", () => {
    keyboard = keyBox.checked;
    if (!keyboard) letGo();
  });

  const setSpeed = (name) => {
    speed = name;
    for (const [n, b] of Object.entries(speedButtons)) b.setAttribute("aria-pressed", String(n === name));
    for (const [n, b] of Object.entries(speedButtons)) b.style.fontWeight = n === name ? "bold" : "normal";
  };
  setSpeed(speed);

  // ------------------------------------------------------------------ inputs
  const typing = (target) =>
    target instanceof HTMLElement && (target.isContentEditable || ["INPUT", "TEXTAREA", "SELECT"].includes(target.tagName)) && target !== keyBox;

  // Capture phase: a jog key is the jog pad's alone while keyboard jogging is on (viser
  // moves its camera with W, A, S, D, Q and E otherwise).
  window.addEventListener(
    "keydown",
    (event) => {
      if (!keyboard) return;
      const speedKey = ["Digit1", "Digit2", "Digit3"].indexOf(event.code);
      const map = KEYS[event.code];
      if (speedKey < 0 && !map) return;
      if (typing(event.target)) {
        keyHint.textContent = "keys go to the text box: click the 3-D view to jog";
        return;
      }
      event.preventDefault();
      event.stopPropagation();
      keyHint.textContent = "";
      if (speedKey >= 0) {
        setSpeed(Object.keys(SPEEDS)[speedKey]);
      } else if (!event.repeat) {
        held.set(`key:${event.code}`, map);
        tick();
      }
    },
    true,
  );
  window.addEventListener(
    "keyup",
    (event) => {
      if (held.delete(`key:${event.code}`)) {
        event.stopPropagation();
        tick();
      }
    },
    true,
  );
  // A click in the 3-D view (its canvas, nothing else: a dropdown's list is no text box
  // either) takes the keys back from a text box of the panel.
  window.addEventListener(
    "pointerdown",
    (event) => {
      const inView = event.target instanceof HTMLCanvasElement;
      if (keyboard && inView && typing(document.activeElement)) {
        document.activeElement.blur();
        keyHint.textContent = "";
      }
    },
    true,
  );
  const letGo = () => {
    held.clear();
    pad = [0, 0, 0, 0];
    padHeld = false;
    tick();
  };
  window.addEventListener("blur", letGo);
  document.addEventListener("visibilitychange", () => {
    if (document.hidden) letGo();
  });

  const shaped = (v) => (Math.abs(v) < DEADZONE ? 0 : Math.sign(v) * ((Math.abs(v) - DEADZONE) / (1 - DEADZONE)));
  const readPad = () => {
    const pads = navigator.getGamepads ? Array.from(navigator.getGamepads() || []) : [];
    const gp = pads.find((p) => p && p.connected !== false);
    if (!gp) {
      device.textContent = "gamepad: none (hold LB or RB to jog)";
      if (padHeld) letGo();
      return;
    }
    const pressed = (i) => Boolean(gp.buttons[i] && (gp.buttons[i].pressed || gp.buttons[i].value > 0.5));
    const axes = gp.axes || [];
    const deadman = pressed(4) || pressed(5);
    const open = gp.buttons[7] ? gp.buttons[7].value : 0;
    const close = gp.buttons[6] ? gp.buttons[6].value : 0;
    // Left stick: up = +x, left = +y; right stick: up = +z; triggers: the jaws.
    pad = deadman
      ? [shaped(-(axes[1] || 0)), shaped(-(axes[0] || 0)), shaped(-(axes[3] || 0)), shaped(open - close)]
      : [0, 0, 0, 0];
    const wasHeld = padHeld;
    padHeld = deadman;
    device.textContent = `gamepad: ${gp.id.slice(0, 28)}${deadman ? " (dead-man held)" : ""}`;
    if (wasHeld !== padHeld) tick();
  };

  const command = () => {
    const v = [0, 0, 0, 0];
    for (const [axis, sign] of held.values()) v[axis] += sign;
    for (let i = 0; i < 4; i++) v[i] = Math.max(-1, Math.min(1, v[i] + pad[i]));
    const s = SPEEDS[speed];
    return { velocity_ft_s: [v[0] * s, v[1] * s, v[2] * s], frame, gripper_deg_s: v[3] * GRIPPER_DEG_S };
  };

  // ------------------------------------------------------------------ the link
  const connect = () => {
    const scheme = window.location.protocol === "https:" ? "wss" : "ws";
    socket = new WebSocket(`${scheme}://${window.location.host}/api/v1/servo?page=${window.EMMA_PAGE}`);
    socket.addEventListener("open", () => {
      status.textContent = "ready: take control and choose robotic mode to jog";
    });
    socket.addEventListener("message", (event) => {
      let reply;
      try {
        reply = JSON.parse(event.data);
      } catch (error) {
        return;
      }
      if (reply.status) {
        status.textContent = `refused: ${reply.detail}`;
        status.style.color = "#b00";
        return;
      }
      lastReply = reply;
      status.style.color = "#555";
      const servo = reply.servo;
      if (servo) {
        const v = servo.velocity_ft_s.map((x) => x.toFixed(2)).join(" ");
        live.textContent = `TCP ${v} ft/s (${servo.speed_ft_s.toFixed(2)}), jog ${servo.jog}: ${servo.travelled_ft.toFixed(2)} ft`;
        status.textContent = servo.held ? `held: ${servo.held}` : "jogging";
      }
    });
    let opened = false;
    socket.addEventListener("open", () => {
      opened = true;
      retryMs = 2000;
    });
    socket.addEventListener("close", (event) => {
      socket = null;
      letGo();
      status.textContent = `not connected (${event.reason || "closed"}); trying again`;
      // Refused before it opened (signed out, rights changed, the page not yet known to the
      // station): try again, less and less often.
      if (!opened) retryMs = Math.min(retryMs * 2, 30000);
      window.setTimeout(connect, retryMs);
    });
  };

  const send = (message) => {
    if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(message));
  };

  const tick = () => {
    const message = command();
    const moving = message.velocity_ft_s.some((x) => x !== 0) || message.gripper_deg_s !== 0;
    rates.textContent =
      "commanded " + message.velocity_ft_s.map((x) => x.toFixed(2)).join(" ") +
      ` ft/s, jaws ${message.gripper_deg_s.toFixed(0)} deg/s (${speed})`;
    if (moving) {
      send(message);
    } else if (wasMoving) {
      send(message); // let go: zeros, once
      live.textContent = "let go";
    }
    wasMoving = moving;
  };

  const poll = () => {
    readPad();
    window.requestAnimationFrame(poll);
  };
  window.setInterval(() => {
    readPad(); // also where animation frames are throttled (a background tab lets go)
    if (wasMoving || held.size || padHeld) tick();
  }, SEND_MS);

  // Only for a user who may move the arm (an operator or higher): a viewer's page has no
  // jog pad, as its other controls are disabled.
  const start = async () => {
    try {
      const me = await (await fetch("/api/v1/me", { credentials: "same-origin" })).json();
      if (!me.allowed || !me.allowed.includes("motion")) return;
    } catch (error) {
      return;
    }
    document.body.append(box);
    connect();
    window.requestAnimationFrame(poll);
  };
  if (document.body) start();
  else window.addEventListener("DOMContentLoaded", start);
  window.emmaJogPad = { command, get lastReply() { return lastReply; } };
})();
