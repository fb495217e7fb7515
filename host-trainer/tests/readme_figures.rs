//! Issue 17: every picture the README shows is current.
//!
//! `docs/figures.txt` lists each picture with the command that makes it
//! (`scripts/readme-figures.sh` regenerates them all from that list). This
//! test checks that the README shows exactly the listed pictures, that
//! `docs/` holds no others, and, by running the demo, the comparisons and
//! the rollout at a small size, that each listed picture is still written
//! where the list says and has the size the code draws today. Pixels are
//! not compared: a change in the last bits of every trajectory (a faster
//! exponential in the core, say) moves them without making a figure stale.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `(docs file, source, file in the source's output)` per listed picture.
fn listed() -> Vec<(String, String, String)> {
    let text = std::fs::read_to_string(root().join("docs/figures.txt")).unwrap();
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let cols: Vec<&str> = l.split_whitespace().collect();
            assert_eq!(
                cols.len(),
                3,
                "docs/figures.txt: `{l}` is not `file source path`"
            );
            (cols[0].into(), cols[1].into(), cols[2].into())
        })
        .collect()
}

/// The `docs/…png` pictures the README shows, in order.
fn shown() -> Vec<String> {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let mut out = Vec::new();
    let mut rest = readme.as_str();
    while let Some(i) = rest.find("](docs/") {
        rest = &rest[i + 7..];
        let end = rest.find(')').unwrap();
        let file = &rest[..end];
        if file.ends_with(".png") {
            out.push(file.to_string());
        }
    }
    out
}

/// Width and height of a PNG file (from its IHDR chunk).
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.len() > 24 && bytes.starts_with(b"\x89PNG\r\n\x1a\n") && &bytes[12..16] == b"IHDR",
        "{} is not a PNG",
        path.display()
    );
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

fn host_trainer(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_host-trainer"))
        .args(args)
        .output()
        .expect("host-trainer runs");
    assert!(
        out.status.success(),
        "host-trainer {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn issue_17_the_readme_shows_exactly_the_listed_pictures_and_docs_holds_no_others() {
    let listed: Vec<String> = listed().into_iter().map(|l| l.0).collect();
    let shown = shown();
    let unique: BTreeSet<&String> = shown.iter().collect();
    assert_eq!(
        unique.len(),
        shown.len(),
        "a picture is shown twice: {shown:?}"
    );
    assert_eq!(
        unique,
        listed.iter().collect::<BTreeSet<_>>(),
        "README.md and docs/figures.txt disagree"
    );
    let in_docs: BTreeSet<String> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".png"))
        .collect();
    assert_eq!(
        in_docs,
        listed.iter().cloned().collect::<BTreeSet<_>>(),
        "docs/ holds pictures the README does not show, or lacks some it does"
    );
}

#[test]
fn issue_17_every_listed_picture_is_still_made_where_the_list_says_at_todays_size() {
    let dir = std::env::temp_dir().join(format!("readme-figures-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = |source: &str| dir.join(source);
    let demo = out("demo");
    host_trainer(&["demo", "--runs", "1", "-o", demo.to_str().unwrap()]);
    let script = std::fs::read_to_string(root().join("scripts/readme-figures.sh")).unwrap();
    let checker = std::fs::read_to_string(root().join("scripts/browser-check.cjs")).unwrap();
    for (file, source, path) in listed() {
        let docs = root().join("docs").join(&file);
        let made = match source.as_str() {
            "demo" => demo.join(&path),
            s if s.starts_with("compare-") => {
                let task = &s["compare-".len()..];
                assert!(
                    script.contains("compare --task \"$task\"") && script.contains(task),
                    "scripts/readme-figures.sh does not run {s}"
                );
                let o = out(s);
                if !o.join(&path).exists() {
                    host_trainer(&[
                        "compare",
                        "--task",
                        task,
                        "--algos",
                        "power,enac",
                        "--runs",
                        "1",
                        "--rollouts",
                        "20",
                        "-o",
                        o.to_str().unwrap(),
                    ]);
                }
                o.join(&path)
            }
            "rollout-imitated" => {
                let o = out(&source);
                std::fs::create_dir_all(&o).unwrap();
                let policy = demo.join("ball-in-cup/imitated.json");
                host_trainer(&[
                    "rollout",
                    "--task",
                    "ball-in-cup",
                    "--policy",
                    policy.to_str().unwrap(),
                    "-o",
                    o.join("rollout.csv").to_str().unwrap(),
                    "--plot",
                    o.join(&path).to_str().unwrap(),
                ]);
                o.join(&path)
            }
            "browser" => {
                // Chromium is not here; check that the browser check takes
                // this screenshot of a page the demo writes.
                let (page, moment) = path
                    .split_once("-replay-")
                    .unwrap_or_else(|| panic!("{path}: not <dir>-replay-<moment>.png"));
                assert!(
                    demo.join(page).join("replay.html").exists(),
                    "{file}: the demo writes no {page}/replay.html"
                );
                let moment = moment.trim_end_matches(".png");
                let label = moment.strip_prefix("clips-").unwrap_or(moment);
                assert!(
                    checker.contains(&format!("'{label}'")) || checker.contains(moment),
                    "{file}: scripts/browser-check.cjs takes no `{moment}` screenshot"
                );
                png_size(&docs);
                continue;
            }
            other => panic!("{file}: unknown source `{other}` in docs/figures.txt"),
        };
        assert!(made.exists(), "{file}: {source} no longer writes {path}");
        assert_eq!(
            png_size(&docs),
            png_size(&made),
            "docs/{file} is stale: run scripts/readme-figures.sh"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
