//! An animated replay of ball-in-a-cup rollouts as one self-contained HTML
//! file (no network, no libraries): a side view (x–z) and a top view (x–y)
//! of the cup, the string and the ball, drawn on a canvas, one rollout per
//! row, played in real time with a slider to scrub.

use std::fmt::Write as _;

use sim_harness::tasks::ball_in_cup::physics::TOY;
use sim_harness::Trace;

/// One rollout to replay.
#[derive(Debug, Clone, Copy)]
pub struct Clip<'a> {
    /// Shown above it (e.g. "learned coupling, 2× σ: in the cup").
    pub title: &'a str,
    /// Its trace (needs `t`, `cup_*`, `ball_*`).
    pub trace: &'a Trace,
}

/// Every `STRIDE`-th 2 ms tick is kept: 100 frames per second of motion,
/// played one per `2 · STRIDE` ms, i.e. in real time.
const STRIDE: usize = 5;

fn series(trace: &Trace, name: &str) -> String {
    let values = trace.column(name).unwrap_or_default();
    let mut out = String::from("[");
    for (i, v) in values.iter().step_by(STRIDE).enumerate() {
        if i > 0 {
            out.push(',');
        }
        if v.is_finite() {
            let _ = write!(out, "{v:.4}");
        } else {
            out.push_str("null");
        }
    }
    out.push(']');
    out
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The HTML page replaying `clips`.
pub fn html(title: &str, clips: &[Clip<'_>]) -> String {
    let mut data = String::from("[");
    for (i, clip) in clips.iter().enumerate() {
        if i > 0 {
            data.push(',');
        }
        let _ = write!(
            data,
            "{{\"title\":\"{}\",\"t\":{},\"cx\":{},\"cy\":{},\"cz\":{},\"bx\":{},\"by\":{},\"bz\":{}}}",
            escape(clip.title).replace('\\', "\\\\"),
            series(clip.trace, "t"),
            series(clip.trace, "cup_x"),
            series(clip.trace, "cup_y"),
            series(clip.trace, "cup_z"),
            series(clip.trace, "ball_x"),
            series(clip.trace, "ball_y"),
            series(clip.trace, "ball_z"),
        );
    }
    data.push(']');
    let mut page = String::new();
    let _ = write!(
        page,
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font-family: sans-serif; margin: 1em; }}
canvas {{ border: 1px solid #ccc; margin-right: 8px; }}
.clip {{ margin-bottom: 1.2em; }}
</style></head><body>
<h2>{title}</h2>
<p>Side view (x–z, left) and top view (x–y, right) of the cup (blue), the string and the
ball (red), from the simulation the core drove at 500 Hz. Time: <span id="time">0.00</span> s
<input id="scrub" type="range" min="0" max="1000" value="0" style="width:300px">
<button id="play">pause</button></p>
<div id="clips"></div>
<script>
const clips = {data};
const R = {radius}, H = {height}, BALL = {ball};
const root = document.getElementById('clips');
const views = clips.map(c => {{
  const div = document.createElement('div'); div.className = 'clip';
  const h = document.createElement('h3'); h.textContent = c.title; div.appendChild(h);
  const side = document.createElement('canvas'); side.width = 420; side.height = 420;
  const top = document.createElement('canvas'); top.width = 420; top.height = 420;
  div.appendChild(side); div.appendChild(top); root.appendChild(div);
  const all = (a, b) => a.concat(b).filter(v => v !== null);
  const box = (u, v) => {{
    const us = all(u[0], u[1]), vs = all(v[0], v[1]);
    const lo = [Math.min(...us), Math.min(...vs)], hi = [Math.max(...us), Math.max(...vs)];
    const span = Math.max(hi[0] - lo[0], hi[1] - lo[1], 0.2) * 1.15;
    return {{ cu: (lo[0] + hi[0]) / 2, cv: (lo[1] + hi[1]) / 2, span }};
  }};
  return {{ c, side, top, sb: box([c.cx, c.bx], [c.cz, c.bz]), tb: box([c.cx, c.bx], [c.cy, c.by]) }};
}});
function draw(view, canvas, b, u, v, k, cupShape) {{
  const g = canvas.getContext('2d'), W = canvas.width;
  const px = x => W / 2 + (x - b.cu) / b.span * W, py = y => W / 2 - (y - b.cv) / b.span * W;
  g.clearRect(0, 0, W, W);
  g.strokeStyle = '#eee'; g.beginPath();
  for (let i = 0; i <= k; i++) {{ if (u[1][i] !== null) g.lineTo(px(u[1][i]), py(v[1][i])); }}
  g.stroke();
  const cu = u[0][k], cv = v[0][k], bu = u[1][k], bv = v[1][k];
  g.strokeStyle = '#999'; g.beginPath(); g.moveTo(px(cu), py(cv)); g.lineTo(px(bu), py(bv)); g.stroke();
  g.strokeStyle = '#1f77b4'; g.lineWidth = 3; g.beginPath();
  if (cupShape) {{ g.moveTo(px(cu - R), py(cv + H)); g.lineTo(px(cu - R), py(cv)); g.lineTo(px(cu + R), py(cv)); g.lineTo(px(cu + R), py(cv + H)); }}
  else {{ g.arc(px(cu), py(cv), R / b.span * W, 0, 2 * Math.PI); }}
  g.stroke(); g.lineWidth = 1;
  g.fillStyle = '#d62728'; g.beginPath(); g.arc(px(bu), py(bv), Math.max(3, BALL / b.span * W), 0, 2 * Math.PI); g.fill();
}}
const n = Math.max(...clips.map(c => c.t.length));
let frame = 0, playing = true;
const scrub = document.getElementById('scrub'), button = document.getElementById('play');
button.onclick = () => {{ playing = !playing; button.textContent = playing ? 'pause' : 'play'; }};
scrub.oninput = () => {{ frame = Math.round(scrub.value / 1000 * (n - 1)); render(); }};
function render() {{
  for (const w of views) {{
    const k = Math.min(frame, w.c.t.length - 1);
    draw(w, w.side, w.sb, [w.c.cx, w.c.bx], [w.c.cz, w.c.bz], k, true);
    draw(w, w.top, w.tb, [w.c.cx, w.c.bx], [w.c.cy, w.c.by], k, false);
  }}
  const t = clips[0].t[Math.min(frame, clips[0].t.length - 1)];
  document.getElementById('time').textContent = t.toFixed(2);
  scrub.value = frame / Math.max(1, n - 1) * 1000;
}}
setInterval(() => {{ if (playing) {{ frame = (frame + 1) % (n + 50); render(); }} }}, {interval});
render();
</script></body></html>
"#,
        title = escape(title),
        data = data,
        radius = TOY.cup_radius,
        height = TOY.cup_height,
        ball = TOY.ball_radius,
        interval = STRIDE * 2,
    );
    page
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_carries_every_clip_and_no_nan() {
        let trace = Trace {
            columns: ["t", "cup_x", "cup_y", "cup_z", "ball_x", "ball_y", "ball_z"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            rows: (0..20)
                .map(|i| {
                    let t = i as f64 * 0.002;
                    vec![t, t, 0.0, 0.0, t, f64::NAN, -0.4]
                })
                .collect(),
        };
        let page = html(
            "a <test>",
            &[
                Clip {
                    title: "first",
                    trace: &trace,
                },
                Clip {
                    title: "second",
                    trace: &trace,
                },
            ],
        );
        assert!(page.contains("\"title\":\"first\"") && page.contains("\"title\":\"second\""));
        assert!(page.contains("a &lt;test&gt;"));
        assert!(!page.contains("NaN"), "non-finite values become null");
        // 20 ticks at a stride of 5: 4 frames.
        assert!(page.contains("\"t\":[0.0000,0.0100,0.0200,0.0300]"));
    }
}
