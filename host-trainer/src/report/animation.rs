//! The animated replay of ball-in-a-cup rollouts: one self-contained HTML
//! page (no network, no libraries) that says in words what was perturbed
//! and what became of each rollout, and draws each one in a side view
//! (x–z) and a top view (x–y) on canvases, all on one scale, with speed
//! control, frame stepping and a marker where the ball came down through
//! the rim plane.
//!
//! The geometry is computed in Rust ([`super::scene`]) and embedded as
//! JSON; the drawing is `replay.js`, the styles `replay.css`, both beside
//! this file and compiled in. The page exposes `window.__replay` (set the
//! replay's time, list the drawn objects' boxes per canvas) for the
//! browser check in `scripts/browser-check.sh`.

use std::fmt::Write as _;

use super::scene::{Clip, Scene};

/// The drawing code.
const SCRIPT: &str = include_str!("replay.js");
/// The styles.
const STYLE: &str = include_str!("replay.css");

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `v` with an explicit sign and a typographic minus.
fn signed(v: f64, decimals: usize) -> String {
    let text = format!("{v:+.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.trim_matches(['0', '.']).is_empty() => format!("{:.decimals$}", 0.0),
        Some(rest) => format!("\u{2212}{rest}"),
        None => text,
    }
}

/// The paragraph that says what the ball started with.
fn perturbation_text(scene: &Scene) -> String {
    let Some(p) = scene.perturbation else {
        return "<p>The trace does not record the ball's initial state.</p>".into();
    };
    let scale = if p.scale == 0.0 {
        "No perturbation: the ball starts at rest straight below the cup.".to_string()
    } else {
        format!(
            "This perturbation was drawn at {scale}× σ: in training (§4.5) each of the four is \
             drawn from a normal distribution with standard deviation σ = {sp:.0} mm (position) \
             or σ = {sv:.0} mm/s (velocity); here from one {wide}.",
            scale = p.scale,
            wide = if p.scale == 2.0 {
                "twice as wide".to_string()
            } else {
                format!("{} times as wide", p.scale)
            },
            sp = p.sigma_mm,
            sv = p.sigma_mm_s,
        )
    };
    format!(
        "<p class=\"perturbation\"><b>What was perturbed.</b> Every clip starts from the same \
         initial state: the ball, hanging on its taut string, was moved off its resting place \
         straight below the cup by <b>Δx = {} mm</b>, <b>Δy = {} mm</b> and pushed with \
         <b>Δẋ = {} mm/s</b>, <b>Δẏ = {} mm/s</b>. {scale}</p>",
        signed(p.dx_mm, 1),
        signed(p.dy_mm, 1),
        signed(p.dvx_mm_s, 0),
        signed(p.dvy_mm_s, 0),
    )
}

/// The table of outcomes, one row per clip.
fn outcome_table(scene: &Scene) -> String {
    let mut rows = String::new();
    for clip in &scene.clips {
        let class = if clip.success { "caught" } else { "missed" };
        let _ = write!(
            rows,
            "<tr class=\"{class}\"><td>{}</td><td><b>{}</b></td><td>{}</td></tr>",
            escape(&clip.name),
            escape(&clip.verdict),
            escape(&clip.sentence)
        );
    }
    format!(
        "<table class=\"outcomes\"><thead><tr><th>coupling</th><th>result</th>\
         <th>at the rim plane (eq. 4.18)</th></tr></thead><tbody>{rows}</tbody></table>"
    )
}

/// The HTML page replaying `clips`, one perturbation drawn at `scale` × σ.
pub fn html(title: &str, clips: &[Clip<'_>], scale: f64) -> String {
    let scene = Scene::new(title, clips, scale);
    let mut page = String::new();
    let _ = write!(
        page,
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
{STYLE}</style></head><body>
<h1>{title}</h1>
<p>Each column replays one rollout from the simulation the control core drove at 500 Hz,
drawn every 10 ms: a <b>side view</b> (x–z) and under it a <b>top view</b> (x–y, seen from
above) of the cup (blue), the string (grey) and the ball (red) with its trail. Every clip and
view is drawn on <b>one scale</b> (the 10 cm bar), so distances compare by eye.</p>
{perturbation}
{outcomes}
<div id="controls">
<button id="restart" title="back to the start (Home)">◀◀ start</button>
<button id="back" title="one frame (10 ms) back (←)">◀ frame</button>
<button id="play" title="play or pause (space)">pause</button>
<button id="forward" title="one frame (10 ms) on (→)">frame ▶</button>
<span class="speed">speed
<label><input type="radio" name="speed" value="0.25"> ¼×</label>
<label><input type="radio" name="speed" value="0.5"> ½×</label>
<label><input type="radio" name="speed" value="1" checked> 1×</label></span>
<input id="scrub" type="range" min="0" max="0" value="0" step="1" aria-label="time">
<span id="time">t = 0.00 s</span>
</div>
<p class="legend"><span class="key cup"></span> cup (its axis and opening as drawn)
<span class="key string"></span> string <span class="key ball"></span> ball
<span class="key trail"></span> the ball's trail <span class="key marker"></span> where the
ball came down through the rim plane. Top view: the ball is drawn <b>pale and dashed while it
is below the rim</b> and solid above it, and the text beside it says how far above or below the
rim it is. The ground line only shows which way is down; the simulation has no
floor.</p>
<div id="clips"></div>
<noscript><p>The replay needs JavaScript; the table above says what happened.</p></noscript>
<script>
const REPLAY = {data};
</script>
<script>
{SCRIPT}</script>
</body></html>
"#,
        title = escape(title),
        perturbation = perturbation_text(&scene),
        outcomes = outcome_table(&scene),
        data = scene.to_script_json(),
    );
    page
}

#[cfg(test)]
mod tests {
    use sim_harness::Trace;

    use super::super::scene::Verdict;
    use super::*;

    fn trace() -> Trace {
        let columns = [
            "t", "cup_x", "cup_y", "cup_z", "ball_x", "ball_y", "ball_z", "ext0", "ext1", "ext2",
            "ext0.vel", "ext1.vel", "ext2.vel",
        ];
        Trace {
            columns: columns.iter().map(|s| s.to_string()).collect(),
            rows: (0..20)
                .map(|i| {
                    let t = i as f64 * 0.002;
                    vec![
                        t,
                        t,
                        0.0,
                        0.0,
                        t,
                        f64::NAN,
                        -0.4,
                        0.0123,
                        -0.0045,
                        -0.4,
                        0.153,
                        -0.08,
                        0.0,
                    ]
                })
                .collect(),
        }
    }

    #[test]
    fn issue_17_the_page_says_what_was_perturbed_and_what_became_of_each_clip() {
        let trace = trace();
        let caught = Verdict {
            success: true,
            miss_distance: Some(0.004),
            crossing_row: Some(10),
        };
        let missed = Verdict {
            success: false,
            miss_distance: Some(0.0934),
            crossing_row: Some(12),
        };
        let page = html(
            "a <test>",
            &[
                Clip {
                    name: "learned coupling",
                    trace: &trace,
                    verdict: caught,
                },
                Clip {
                    name: "no coupling",
                    trace: &trace,
                    verdict: missed,
                },
            ],
            2.0,
        );
        assert!(page.contains("<h1>a &lt;test&gt;</h1>"));
        for text in [
            "Δx = +12.3 mm",
            "Δy = \u{2212}4.5 mm",
            "Δẋ = +153 mm/s",
            "Δẏ = \u{2212}80 mm/s",
            "drawn at 2× σ",
            "σ = 10 mm (position)",
            "σ = 100 mm/s (velocity)",
            "<td>learned coupling</td><td><b>in the cup</b></td>",
            "<td>no coupling</td><td><b>missed by 93 mm</b></td>",
            "¼×",
            "½×",
            "◀ frame",
            "window.__replay",
        ] {
            assert!(page.contains(text), "the page lacks {text}");
        }
        assert!(!page.contains("NaN"), "non-finite values become null");
        let script = page.split("const REPLAY = ").nth(1).unwrap();
        assert!(script.contains("\"name\":\"learned coupling\""));
    }

    #[test]
    fn signs_are_explicit_and_zero_has_none() {
        assert_eq!(signed(12.34, 1), "+12.3");
        assert_eq!(signed(-4.5, 1), "\u{2212}4.5");
        assert_eq!(signed(-0.01, 1), "0.0");
    }
}
