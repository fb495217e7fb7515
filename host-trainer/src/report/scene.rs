//! What the replay page draws, computed once in Rust: per rollout the
//! cup's pose, the ball and (on the joint-space task) the WAM's link chain
//! every 10 ms, the moment the ball came down through the rim plane and
//! the verdict; for the page the perturbation the ball started with and one
//! box in world coordinates that holds every drawn object of every clip, so
//! that all clips and views share one scale.
//!
//! The perturbation is read off the trace's first row, the state the plant
//! was placed in before the first tick (the ball relative to the cup, and
//! its velocity relative to the cup's, which is at rest): that is what the
//! ball started with, whichever way the task drew it from the seed.

use serde::Serialize;
use sim_harness::tasks::ball_in_cup::physics::TOY;
use sim_harness::tasks::ball_in_cup::task::{POSITION_PERTURBATION, VELOCITY_PERTURBATION};
use sim_harness::tasks::ball_in_cup::wam;
use sim_harness::{Trace, DT};

/// Every `STRIDE`-th 2 ms tick is a frame: 100 frames per second of motion.
pub const STRIDE: usize = 5;

/// Room around the drawn objects, m.
const MARGIN: f64 = 0.04;

/// What became of one rollout, as the task judged it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    /// The ball was in the cup at the end.
    pub success: bool,
    /// Distance from the cup's axis where the ball came down through the
    /// rim plane, m (`Outcome::miss_distance`); `None` if it never did.
    pub miss_distance: Option<f64>,
    /// The trace row just after the tick in which it did.
    pub crossing_row: Option<usize>,
}

impl Verdict {
    /// Short: "in the cup", "missed by 93 mm".
    pub fn short(&self) -> String {
        match (self.success, self.miss_distance) {
            (true, _) => "in the cup".into(),
            (false, Some(d)) if d < TOY.cup_radius => {
                format!(
                    "came down inside the rim ({:.0} mm from the axis) but fell out",
                    d * 1e3
                )
            }
            (false, Some(d)) => format!("missed by {:.0} mm", d * 1e3),
            (false, None) => "missed: never came down through the rim plane".into(),
        }
    }

    /// The sentence under the clip.
    pub fn sentence(&self, crossing_time: Option<f64>) -> String {
        let at = crossing_time.map_or(String::new(), |t| format!(" at t = {t:.2} s"));
        match self.miss_distance {
            Some(d) => format!(
                "The ball came down through the rim plane{at}, {:.1} mm from the cup's axis \
                 (the rim is {:.0} mm from it): {}.",
                d * 1e3,
                TOY.cup_radius * 1e3,
                self.short()
            ),
            None => format!("{}.", capitalized(&self.short())),
        }
    }
}

fn capitalized(text: &str) -> String {
    let mut chars = text.chars();
    chars
        .next()
        .map_or(String::new(), |c| c.to_uppercase().chain(chars).collect())
}

/// The ball's initial perturbation, in mm and mm/s, with the scale it was
/// drawn at (multiples of the training σ).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Perturbation {
    /// Δx, mm.
    pub dx_mm: f64,
    /// Δy, mm.
    pub dy_mm: f64,
    /// Δẋ, mm/s.
    pub dvx_mm_s: f64,
    /// Δẏ, mm/s.
    pub dvy_mm_s: f64,
    /// Drawn at this many σ.
    pub scale: f64,
    /// σ of the position, mm.
    pub sigma_mm: f64,
    /// σ of the velocity, mm/s.
    pub sigma_mm_s: f64,
}

impl Perturbation {
    /// Read off `trace`'s first row (`ext0`, `ext1`, `ext0.vel`, `ext1.vel`);
    /// `None` without those columns or rows.
    pub fn from_trace(trace: &Trace, scale: f64) -> Option<Self> {
        let first = |name: &str| trace.column(name)?.first().copied();
        Some(Self {
            dx_mm: 1e3 * first("ext0")?,
            dy_mm: 1e3 * first("ext1")?,
            dvx_mm_s: 1e3 * first("ext0.vel")?,
            dvy_mm_s: 1e3 * first("ext1.vel")?,
            scale,
            sigma_mm: 1e3 * POSITION_PERTURBATION,
            sigma_mm_s: 1e3 * VELOCITY_PERTURBATION,
        })
    }
}

/// One rollout to replay.
#[derive(Debug, Clone, Copy)]
pub struct Clip<'a> {
    /// What it is, e.g. "learned coupling".
    pub name: &'a str,
    /// Its trace (needs `t`, `cup_*`, `ball_*`; `j1.cmd`…`j7.cmd` for the arm).
    pub trace: &'a Trace,
    /// What became of it.
    pub verdict: Verdict,
}

/// Where the ball came down through the rim plane.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Crossing {
    /// The first frame at or after it.
    pub frame: usize,
    /// Its time, s.
    pub t: f64,
    /// The ball then.
    pub ball: [f64; 3],
    /// The cup's origin then.
    pub cup: [f64; 3],
    /// The label at the marker.
    pub label: String,
}

/// A clip as the page gets it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClipData {
    /// What it is.
    pub name: String,
    /// "in the cup", "missed by 93 mm", …
    pub verdict: String,
    /// The sentence under it.
    pub sentence: String,
    /// Whether the ball stayed in.
    pub success: bool,
    /// The rim-plane crossing.
    pub crossing: Option<Crossing>,
    /// Time of each frame, s.
    pub t: Vec<f64>,
    /// The cup frame's origin (bottom centre, the string's anchor).
    pub cup: Vec<[f64; 3]>,
    /// The cup's axis (unit, pointing out of its opening).
    pub axis: Vec<[f64; 3]>,
    /// The ball's centre (`null` where the trace has none).
    pub ball: Vec<[f64; 3]>,
    /// The arm's link chain, base to cup (joint-space task only).
    pub arm: Option<Vec<[[f64; 3]; 8]>>,
}

/// An axis-aligned box in world coordinates, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WorldBox {
    /// x extent.
    pub x: [f64; 2],
    /// y extent.
    pub y: [f64; 2],
    /// z extent.
    pub z: [f64; 2],
}

impl WorldBox {
    fn empty() -> Self {
        Self {
            x: [f64::INFINITY, f64::NEG_INFINITY],
            y: [f64::INFINITY, f64::NEG_INFINITY],
            z: [f64::INFINITY, f64::NEG_INFINITY],
        }
    }

    /// Grows to hold a sphere of radius `r` at `p` (ignored if not finite).
    fn hold(&mut self, p: [f64; 3], r: f64) {
        if !p.iter().all(|v| v.is_finite()) {
            return;
        }
        for (range, v) in [&mut self.x, &mut self.y, &mut self.z].into_iter().zip(p) {
            range[0] = range[0].min(v - r);
            range[1] = range[1].max(v + r);
        }
    }

    /// Nothing held yet (or only non-finite points).
    fn is_empty(&self) -> bool {
        self.x[0] > self.x[1] || !self.x[0].is_finite()
    }

    /// Whether `p` is inside.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        [self.x, self.y, self.z]
            .iter()
            .zip(p)
            .all(|(r, v)| v >= r[0] && v <= r[1])
    }
}

/// The page's data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scene {
    /// Across the top.
    pub title: String,
    /// Seconds of motion per frame.
    pub dt: f64,
    /// The ball's initial perturbation, shared by every clip.
    pub perturbation: Option<Perturbation>,
    /// Cup radius, depth, ball radius, string length, m.
    pub toy: [f64; 4],
    /// Holds every drawn object of every clip and frame, the ground line
    /// and a margin: one scale for all clips and views.
    pub world: WorldBox,
    /// The ground line's height, m: below everything drawn (the simulation
    /// has no floor; it is there to show which way is down).
    pub ground: f64,
    /// The clips.
    pub clips: Vec<ClipData>,
}

fn point(row: &[f64], columns: [Option<usize>; 3]) -> [f64; 3] {
    columns.map(|c| c.and_then(|c| row.get(c)).copied().unwrap_or(f64::NAN))
}

/// The rounded value (0.1 mm), so that the page stays small.
fn round(p: [f64; 3]) -> [f64; 3] {
    p.map(|v| (v * 1e4).round() / 1e4)
}

/// The joint angles of a row, if the trace has `j1.cmd`…`j7.cmd`.
fn joints(trace: &Trace, row: &[f64]) -> Option<wam::Joints> {
    let mut q = [0.0; 7];
    for (j, qj) in q.iter_mut().enumerate() {
        let c = trace
            .columns
            .iter()
            .position(|n| *n == format!("j{}.cmd", j + 1))?;
        *qj = *row.get(c)?;
    }
    Some(q)
}

fn clip_data(clip: &Clip<'_>, world: &mut WorldBox) -> ClipData {
    let trace = clip.trace;
    let col = |n: &str| trace.columns.iter().position(|c| c == n);
    let cup_cols = [col("cup_x"), col("cup_y"), col("cup_z")];
    let ball_cols = [col("ball_x"), col("ball_y"), col("ball_z")];
    let t_col = col("t");
    let has_arm = trace
        .rows
        .first()
        .is_some_and(|r| joints(trace, r).is_some());
    let (mut t, mut cup, mut axis, mut ball) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut arm = Vec::new();
    let (r, h, b) = (TOY.cup_radius, TOY.cup_height, TOY.ball_radius);
    for row in trace.rows.iter().step_by(STRIDE) {
        let c = point(row, cup_cols);
        let p = point(row, ball_cols);
        // The cup's axis from the arm's kinematics; upright for the Cartesian task.
        let (a, links) = match joints(trace, row).filter(|_| has_arm) {
            Some(q) => (wam::axis(&wam::forward(&q).1), Some(wam::link_chain(&q))),
            None => ([0.0, 0.0, 1.0], None),
        };
        // The cup: its bottom and its rim, each a disc of radius r.
        world.hold(c, r);
        world.hold([c[0] + h * a[0], c[1] + h * a[1], c[2] + h * a[2]], r);
        world.hold(p, b);
        if let Some(links) = links {
            for l in links {
                world.hold(l, 0.02);
            }
            arm.push(links.map(round));
        }
        let time = t_col.and_then(|c| row.get(c)).copied().unwrap_or(f64::NAN);
        t.push((time * 1e4).round() / 1e4);
        cup.push(round(c));
        axis.push(round(a));
        ball.push(round(p));
    }
    let crossing = clip.verdict.crossing_row.and_then(|k| {
        let row = trace.rows.get(k)?;
        Some(Crossing {
            frame: k.div_ceil(STRIDE),
            t: k as f64 * DT,
            ball: round(point(row, ball_cols)),
            cup: round(point(row, cup_cols)),
            label: clip.verdict.short(),
        })
    });
    ClipData {
        name: clip.name.to_string(),
        verdict: clip.verdict.short(),
        sentence: clip.verdict.sentence(crossing.as_ref().map(|c| c.t)),
        success: clip.verdict.success,
        crossing,
        t,
        cup,
        axis,
        ball,
        arm: has_arm.then_some(arm),
    }
}

impl Scene {
    /// The scene of `clips` (one perturbation, drawn at `scale` × σ).
    pub fn new(title: &str, clips: &[Clip<'_>], scale: f64) -> Self {
        let mut world = WorldBox::empty();
        let data: Vec<ClipData> = clips.iter().map(|c| clip_data(c, &mut world)).collect();
        if world.is_empty() {
            world = WorldBox {
                x: [-0.5, 0.5],
                y: [-0.5, 0.5],
                z: [-0.5, 0.5],
            };
        }
        let ground = world.z[0] - MARGIN;
        // The arm stands on a pedestal down to the ground line.
        world.z[0] = ground - 0.01;
        for range in [&mut world.x, &mut world.y, &mut world.z] {
            range[0] -= MARGIN;
            range[1] += MARGIN;
        }
        Self {
            title: title.to_string(),
            dt: STRIDE as f64 * DT,
            perturbation: clips
                .first()
                .and_then(|c| Perturbation::from_trace(c.trace, scale)),
            toy: [
                TOY.cup_radius,
                TOY.cup_height,
                TOY.ball_radius,
                TOY.string_length,
            ],
            world,
            ground,
            clips: data,
        }
    }

    /// The scene as JSON that is safe inside a `<script>` element.
    pub fn to_script_json(&self) -> String {
        serde_json::to_string(self)
            .unwrap_or_else(|_| "null".into())
            .replace("</", "<\\/")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(rows: usize) -> Trace {
        let columns = [
            "t", "cup_x", "cup_y", "cup_z", "ball_x", "ball_y", "ball_z", "ext0", "ext1", "ext2",
            "ext0.vel", "ext1.vel", "ext2.vel",
        ];
        Trace {
            columns: columns.iter().map(|s| s.to_string()).collect(),
            rows: (0..rows)
                .map(|i| {
                    let t = i as f64 * DT;
                    vec![
                        t,
                        t,
                        0.0,
                        0.0,
                        0.012 + t,
                        -0.004,
                        -0.39,
                        0.012,
                        -0.004,
                        -0.39,
                        0.15,
                        -0.05,
                        0.0,
                    ]
                })
                .collect(),
        }
    }

    #[test]
    fn issue_17_the_perturbation_is_read_off_the_first_row_in_mm() {
        let p = Perturbation::from_trace(&trace(3), 2.0).unwrap();
        assert!((p.dx_mm - 12.0).abs() < 1e-9 && (p.dy_mm + 4.0).abs() < 1e-9);
        assert!((p.dvx_mm_s - 150.0).abs() < 1e-9 && (p.dvy_mm_s + 50.0).abs() < 1e-9);
        assert_eq!((p.sigma_mm, p.sigma_mm_s, p.scale), (10.0, 100.0, 2.0));
        let bare = Trace {
            columns: vec!["t".into()],
            rows: vec![vec![0.0]],
        };
        assert!(Perturbation::from_trace(&bare, 1.0).is_none());
    }

    #[test]
    fn issue_17_one_box_holds_every_clip_and_the_ground_is_below_everything() {
        let near = trace(50);
        let mut far = trace(50);
        for row in &mut far.rows {
            row[4] += 0.5;
        }
        let verdict = Verdict {
            success: false,
            miss_distance: Some(0.0934),
            crossing_row: Some(12),
        };
        let scene = Scene::new(
            "t",
            &[
                Clip {
                    name: "a",
                    trace: &near,
                    verdict,
                },
                Clip {
                    name: "b",
                    trace: &far,
                    verdict,
                },
            ],
            2.0,
        );
        for clip in &scene.clips {
            for (c, b) in clip.cup.iter().zip(&clip.ball) {
                assert!(scene.world.contains(*c) && scene.world.contains(*b));
                assert!(scene.ground < b[2] - TOY.ball_radius && scene.ground < c[2]);
            }
        }
        assert!(scene.world.contains([0.5 + 0.012 + 0.098, -0.004, -0.39]));
        assert_eq!(scene.clips[0].t.len(), 10, "50 ticks at a stride of 5");
        let crossing = scene.clips[0].crossing.as_ref().unwrap();
        assert_eq!(
            (crossing.frame, crossing.label.as_str()),
            (3, "missed by 93 mm")
        );
        assert!(scene.clips[0].arm.is_none(), "no joints, no arm");
    }

    #[test]
    fn issue_17_the_verdicts_say_in_the_cup_or_by_how_much_it_missed() {
        let v = |success, miss| Verdict {
            success,
            miss_distance: miss,
            crossing_row: None,
        };
        assert_eq!(v(true, Some(0.004)).short(), "in the cup");
        assert_eq!(v(false, Some(0.0934)).short(), "missed by 93 mm");
        assert!(v(false, None).short().contains("never came down"));
        assert!(v(false, Some(0.01)).short().contains("fell out"));
        let s = v(false, Some(0.0934)).sentence(Some(1.1));
        assert!(s.contains("at t = 1.10 s") && s.contains("93.4 mm"), "{s}");
    }

    #[test]
    fn the_json_cannot_close_its_script_element() {
        let scene = Scene::new(
            "</script><b>",
            &[Clip {
                name: "x",
                trace: &trace(5),
                verdict: Verdict {
                    success: true,
                    miss_distance: None,
                    crossing_row: None,
                },
            }],
            1.0,
        );
        let json = scene.to_script_json();
        assert!(!json.contains("</script>") && json.contains("<\\/script>"));
        assert!(!json.contains("NaN"));
    }
}
