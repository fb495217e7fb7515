// The replay of ball-in-a-cup rollouts (host-trainer's report::animation).
// `REPLAY` is the scene computed by report::scene: per clip the cup's
// origin and axis, the ball and (joint-space task) the WAM's link chain per
// frame, the rim-plane crossing; one world box that holds all of it.
//
// Every canvas uses one scale, K pixels per metre, chosen so that the world
// box fits both views: distances compare between clips and views by eye.
// Everything drawn is recorded with its bounding box (window.__replay.objects)
// so that a browser check can tell that nothing lies outside its canvas.
'use strict';
(function () {
  const S = REPLAY;
  const COLUMN = 310;                     // each canvas's width, px
  const TOP = 30, BOTTOM = 40, SIDE = 12; // bands for the view name and the scale bar
  const MAX_SIDE_HEIGHT = 560, MIN_TOP_HEIGHT = 190;
  const [R, CUP_H, BALL_R] = S.toy;
  const span = (r) => r[1] - r[0];
  const mid = (r) => 0.5 * (r[0] + r[1]);
  const innerW = COLUMN - 2 * SIDE;
  // One scale: the world box's x across a column, its z down the side view.
  const K = Math.min(innerW / span(S.world.x), (MAX_SIDE_HEIGHT - TOP - BOTTOM) / span(S.world.z));
  const frames = Math.max(1, ...S.clips.map((c) => c.t.length));

  // World to canvas: horizontal is x in both views, vertical z (side) or y (top).
  const U = (x) => SIDE + innerW / 2 + (x - mid(S.world.x)) * K;
  const views = {
    side: {
      name: 'side view (x–z)', up: 'z', range: S.world.z, pick: (p) => [p[0], p[2]],
      height: Math.ceil(span(S.world.z) * K) + TOP + BOTTOM,
    },
    top: {
      name: 'top view (x–y), from above', up: 'y', range: S.world.y, pick: (p) => [p[0], p[1]],
      height: Math.max(MIN_TOP_HEIGHT, Math.ceil(span(S.world.y) * K) + TOP + BOTTOM),
    },
  };
  for (const v of Object.values(views)) {
    v.V = (y) => TOP + (v.height - TOP - BOTTOM) / 2 - (y - mid(v.range)) * K;
  }
  let W = COLUMN, H = views.side.height; // of the canvas being drawn

  let objects = [];
  function note(canvas, name, x0, y0, x1, y1) {
    objects.push({
      canvas: canvas.id, name,
      box: [Math.min(x0, x1), Math.min(y0, y1), Math.max(x0, x1), Math.max(y0, y1)],
    });
  }
  function text(g, canvas, name, s, x, y, opts) {
    const o = Object.assign({ size: 13, align: 'left', color: '#222', weight: '', backdrop: false }, opts || {});
    g.font = `${o.weight} ${o.size}px sans-serif`;
    const w = g.measureText(s).width;
    // Keep labels inside the canvas: shift them in rather than cut them off.
    let left = o.align === 'right' ? x - w : o.align === 'center' ? x - w / 2 : x;
    left = Math.max(2, Math.min(W - 2 - w, left));
    const top = Math.max(2, Math.min(H - 2 - o.size, y - o.size / 2));
    if (o.backdrop) { g.fillStyle = 'rgba(255,255,255,0.85)'; g.fillRect(left - 2, top - 1, w + 4, o.size + 3); }
    g.fillStyle = o.color; g.textAlign = 'left'; g.textBaseline = 'middle';
    g.fillText(s, left, top + o.size / 2);
    note(canvas, name, left, top, left + w, top + o.size);
  }
  function polyline(g, canvas, name, pts, style, width, dash) {
    const ok = pts.filter((p) => p && p.every((v) => v !== null && Number.isFinite(v)));
    if (ok.length < 2) return;
    g.strokeStyle = style; g.lineWidth = width; g.setLineDash(dash || []);
    g.beginPath();
    ok.forEach((p, i) => (i ? g.lineTo(p[0], p[1]) : g.moveTo(p[0], p[1])));
    g.stroke(); g.setLineDash([]);
    const xs = ok.map((p) => p[0]), ys = ok.map((p) => p[1]);
    const h = width / 2;
    note(canvas, name, Math.min(...xs) - h, Math.min(...ys) - h, Math.max(...xs) + h, Math.max(...ys) + h);
  }
  function disc(g, canvas, name, x, y, r, fill, stroke, dash) {
    g.beginPath(); g.arc(x, y, r, 0, 2 * Math.PI);
    if (fill) { g.fillStyle = fill; g.fill(); }
    if (stroke) { g.strokeStyle = stroke; g.lineWidth = 2; g.setLineDash(dash || []); g.stroke(); g.setLineDash([]); }
    note(canvas, name, x - r - 1, y - r - 1, x + r + 1, y + r + 1);
  }
  const finite = (p) => p && p.every((v) => v !== null && Number.isFinite(v));
  const add = (a, b, s) => [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]];

  // The cup in the side view: its cross-section through the axis, a U.
  function cupSide(g, canvas, c, a) {
    const [ax, az] = [a[0], a[2]];
    const n = Math.hypot(ax, az) || 1;
    const perp = [az / n, 0, -ax / n];
    const rim = add(c, a, CUP_H);
    const P = (p) => [U(p[0]), views.side.V(p[2])];
    const pts = [add(rim, perp, R), add(c, perp, R), add(c, perp, -R), add(rim, perp, -R)].map(P);
    g.fillStyle = 'rgba(31,119,180,0.12)';
    g.beginPath(); pts.forEach((p, i) => (i ? g.lineTo(p[0], p[1]) : g.moveTo(p[0], p[1]))); g.fill();
    polyline(g, canvas, 'cup', pts, '#1f77b4', 3);
  }
  // The cup in the top view: its rim, a circle around the axis.
  function cupTop(g, canvas, c, a) {
    const rim = add(c, a, CUP_H);
    g.fillStyle = 'rgba(31,119,180,0.28)';
    g.beginPath(); g.arc(U(rim[0]), views.top.V(rim[1]), R * K, 0, 2 * Math.PI); g.fill();
    disc(g, canvas, 'cup', U(rim[0]), views.top.V(rim[1]), R * K, null, '#1f77b4');
  }

  function scaleBar(g, canvas) {
    const len = 0.1 * K, x = SIDE + 4, y = H - 16;
    polyline(g, canvas, 'scale bar', [[x, y], [x + len, y]], '#222', 3);
    polyline(g, canvas, 'scale bar', [[x, y - 6], [x, y + 6]], '#222', 2);
    polyline(g, canvas, 'scale bar', [[x + len, y - 6], [x + len, y + 6]], '#222', 2);
    text(g, canvas, 'scale label', '10 cm', x + len + 8, y, { size: 13 });
  }
  function axes(g, canvas, up) {
    const x = W - SIDE - 60, y = H - 14;
    polyline(g, canvas, 'axes', [[x, y], [x + 30, y]], '#555', 2);
    polyline(g, canvas, 'axes', [[x, y], [x, y - 24]], '#555', 2);
    text(g, canvas, 'axes', 'x', x + 36, y, { size: 12, color: '#555' });
    text(g, canvas, 'axes', up, x + 6, y - 26, { size: 12, color: '#555' });
  }

  function drawView(clip, canvas, view, k) {
    const g = canvas.getContext('2d');
    W = canvas.width; H = canvas.height;
    g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
    objects = objects.filter((o) => o.canvas !== canvas.id);
    const P = (p) => { const [u, v] = view.pick(p); return [U(u), view.V(v)]; };
    const side = view === views.side;
    text(g, canvas, 'view name', view.name, SIDE, 14, { size: 14, weight: 'bold' });
    text(g, canvas, 'time', `t = ${(k * S.dt).toFixed(2)} s`, W - SIDE, 14, { size: 13, align: 'right' });

    if (side) {
      const y = view.V(S.ground);
      polyline(g, canvas, 'ground', [[SIDE, y], [W - SIDE, y]], '#8c6d46', 2);
      for (let x = SIDE + 6; x < W - SIDE; x += 14) {
        polyline(g, canvas, 'ground', [[x, y + 1], [x - 7, y + 8]], '#b39b7a', 1);
      }
      text(g, canvas, 'ground label', 'ground line (not simulated)', SIDE, y + 17, { size: 11, color: '#8c6d46' });
    }

    const kk = Math.min(k, clip.t.length - 1);
    const c = clip.cup[kk], a = clip.axis[kk], b = clip.ball[kk];
    // The arm: a pedestal from its base to the ground, then the link chain.
    if (clip.arm && clip.arm[kk]) {
      const chain = clip.arm[kk];
      if (side) {
        const base = P(chain[0]);
        polyline(g, canvas, 'pedestal', [base, [base[0], view.V(S.ground)]], '#aaa', 10);
      }
      polyline(g, canvas, 'arm', chain.map(P), '#666', 7);
      chain.forEach((p, i) => { const q = P(p); if (i > 0 && i < 7) disc(g, canvas, 'joint', q[0], q[1], 4, '#333'); });
    }
    // The trail and where the ball started.
    const trail = clip.ball.slice(0, kk + 1).filter(finite).map(P);
    polyline(g, canvas, 'trail', trail, 'rgba(214,39,40,0.6)', 2.5);
    if (finite(clip.ball[0])) {
      const s = P(clip.ball[0]);
      disc(g, canvas, 'start', s[0], s[1], 4, null, 'rgba(214,39,40,0.8)');
      if (side) text(g, canvas, 'start label', 'start', s[0] - 8, s[1] + 2, { size: 11, align: 'right', color: '#a33' });
    }
    if (finite(c) && finite(b)) {
      // Height of the ball above the rim along the cup's axis.
      const above = (b[0] - c[0]) * a[0] + (b[1] - c[1]) * a[1] + (b[2] - c[2]) * a[2] - CUP_H;
      const q = P(b), r = Math.max(3, BALL_R * K);
      const ball = () => {
        if (side || above >= 0) {
          disc(g, canvas, 'ball', q[0], q[1], r, '#d62728');
        } else {
          // Below the rim: pale, dashed, and drawn under the cup.
          const pale = Math.max(0.25, 1 + above / 0.5);
          disc(g, canvas, 'ball', q[0], q[1], r, `rgba(214,39,40,${(0.35 * pale).toFixed(2)})`, '#d62728', [3, 2]);
        }
      };
      polyline(g, canvas, 'string', [P(c), q], '#777', 1.5);
      if (!side && above < 0) ball();
      if (side) cupSide(g, canvas, c, a); else cupTop(g, canvas, c, a);
      if (side || above >= 0) ball();
      if (!side) {
        const cm = Math.round(above * 100);
        const where = cm === 0 ? 'at the rim' : `${Math.abs(cm)} cm ${cm > 0 ? 'above' : 'below'} the rim`;
        text(g, canvas, 'height', where, q[0] + r + 6, q[1] - 12, { size: 12, color: '#8a1c1c', backdrop: true });
      }
    }
    // The rim-plane crossing, once it happened.
    const x = clip.crossing;
    if (x && k >= x.frame) {
      const q = P(x.ball);
      const color = clip.success ? '#1a7f37' : '#b35900';
      if (!side) {
        const centre = P(add(x.cup, clip.axis[Math.min(x.frame, clip.t.length - 1)], CUP_H));
        polyline(g, canvas, 'miss line', [centre, q], color, 2, [4, 3]);
      }
      disc(g, canvas, 'marker', q[0], q[1], 11, null, color);
      // Beside the marker, on the side with more room, clear of the cup.
      const right = q[0] < W / 2;
      const lx = right ? q[0] + 16 : q[0] - 16, align = right ? 'left' : 'right';
      text(g, canvas, 'marker label', `rim plane at ${x.t.toFixed(2)} s:`, lx, q[1] + 22, { size: 12, color, align, backdrop: true });
      text(g, canvas, 'marker label', x.label, lx, q[1] + 38, { size: 13, color, weight: 'bold', align, backdrop: true });
    }
    scaleBar(g, canvas);
    axes(g, canvas, view.up);
  }

  // The page: one column per clip, side views in one row, top views under them.
  const root = document.getElementById('clips');
  root.style.gridTemplateColumns = `repeat(${S.clips.length}, ${COLUMN + 2}px)`;
  const canvas = (id, height, label) => {
    const c = document.createElement('canvas');
    c.width = COLUMN; c.height = height; c.id = id; c.setAttribute('aria-label', label);
    return c;
  };
  const rows = S.clips.map((clip, i) => {
    const head = document.createElement('div'); head.className = 'head ' + (clip.success ? 'caught' : 'missed');
    const h = document.createElement('h2'); h.textContent = `${clip.name}: ${clip.verdict}`; head.appendChild(h);
    const p = document.createElement('p'); p.textContent = clip.sentence; head.appendChild(p);
    if (clip.crossing) {
      const jump = document.createElement('button');
      jump.textContent = `go to the rim-plane crossing (${clip.crossing.t.toFixed(2)} s)`;
      jump.onclick = () => { pause(); show(clip.crossing.frame); };
      head.appendChild(jump);
    }
    head.style.gridColumn = String(i + 1); head.style.gridRow = '1';
    const side = canvas(`side-${i}`, views.side.height, `${clip.name}, side view`);
    const top = canvas(`top-${i}`, views.top.height, `${clip.name}, top view`);
    side.style.gridColumn = top.style.gridColumn = String(i + 1);
    side.style.gridRow = '2'; top.style.gridRow = '3';
    root.appendChild(head); root.appendChild(side); root.appendChild(top);
    return { clip, side, top };
  });

  let frame = 0, playing = true, speed = 1, clock = 0, last = null, hold = 0;
  const scrub = document.getElementById('scrub');
  const button = document.getElementById('play');
  scrub.max = String(frames - 1);
  function render() {
    for (const r of rows) {
      drawView(r.clip, r.side, views.side, frame);
      drawView(r.clip, r.top, views.top, frame);
    }
    document.getElementById('time').textContent = `t = ${(frame * S.dt).toFixed(2)} s`;
    scrub.value = String(frame);
  }
  function show(k) { frame = Math.max(0, Math.min(frames - 1, k)); clock = frame * S.dt; render(); }
  function pause() { playing = false; button.textContent = 'play'; }
  function play() { playing = true; last = null; button.textContent = 'pause'; }
  button.onclick = () => (playing ? pause() : play());
  document.getElementById('back').onclick = () => { pause(); show(frame - 1); };
  document.getElementById('forward').onclick = () => { pause(); show(frame + 1); };
  document.getElementById('restart').onclick = () => show(0);
  scrub.oninput = () => { pause(); show(Number(scrub.value)); };
  for (const input of document.querySelectorAll('input[name=speed]')) {
    input.onchange = () => { speed = Number(input.value); };
  }
  document.addEventListener('keydown', (e) => {
    if (e.key === ' ') { e.preventDefault(); playing ? pause() : play(); }
    else if (e.key === 'ArrowLeft') { pause(); show(frame - 1); }
    else if (e.key === 'ArrowRight') { pause(); show(frame + 1); }
    else if (e.key === 'Home') show(0);
  });
  // Real time times the speed; a second's pause at the end, then again.
  function tick(now) {
    if (playing) {
      if (last !== null) {
        const dt = (now - last) / 1000;
        if (frame >= frames - 1) {
          hold += dt;
          if (hold > 1) { hold = 0; show(0); }
        } else {
          clock += dt * speed;
          const k = Math.min(frames - 1, Math.floor(clock / S.dt));
          if (k !== frame) { frame = k; render(); }
        }
      }
      last = now;
    } else {
      last = null;
    }
    requestAnimationFrame(tick);
  }
  render();
  requestAnimationFrame(tick);

  // For the browser check and for people at the console.
  window.__replay = {
    frames, dt: S.dt, scale: K,
    setTime(t) { pause(); show(Math.round(t / S.dt)); return frame * S.dt; },
    setFrame(k) { pause(); show(k); return frame; },
    time: () => frame * S.dt,
    pause, play,
    setSpeed(s) { speed = s; },
    canvases: () => rows.flatMap((r) => [r.side, r.top]).map((c) => ({ id: c.id, width: c.width, height: c.height })),
    objects: () => objects.map((o) => ({ canvas: o.canvas, name: o.name, box: o.box.slice() })),
    crossings: () => S.clips.map((c) => (c.crossing ? c.crossing.t : null)),
  };
})();
