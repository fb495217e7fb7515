//! No byte string makes a reader panic or allocate without bound: valid
//! files mutated (bytes replaced, bits flipped, cut, bytes inserted or
//! removed, ranges copied, length-sized fields overwritten with extreme
//! values), a million times in a release build:
//!
//! ```text
//! cargo test --release -p recordings --test fuzz
//! RECORDINGS_FUZZ_ITERATIONS=5000000 RECORDINGS_FUZZ_SEED=14 cargo test --release -p recordings --test fuzz -- --nocapture
//! ```
//!
//! A debug build (`cargo test --workspace`) runs a few thousand. The seeds
//! are the small files in `tests/seeds` (made by the official MCAP and C3D
//! Python writers, `scripts/make-recordings.py seeds`), a bag from this
//! crate's writer, and a DEC-float capture from the test writer. Every run
//! is seeded, so a failure replays with the same iteration count.

// A global allocator needs `unsafe impl`; it only forwards to the system
// allocator and refuses oversized requests.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recordings::bag::write::Messages;
use recordings::{bag, c3d, Recording, Series};

/// No single allocation may exceed this: the seeds are a few kilobytes, so
/// anything larger was sized by a corrupt length field. A refused request
/// aborts the test ("memory allocation of … bytes failed").
const ALLOCATION_LIMIT: usize = 64 << 20;

struct Bounded;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Bounded {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        if layout.size() > ALLOCATION_LIMIT {
            return std::ptr::null_mut();
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        if new_size > ALLOCATION_LIMIT {
            return std::ptr::null_mut();
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Bounded = Bounded;

fn seeds() -> Vec<Vec<u8>> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/seeds");
    let mut seeds: Vec<Vec<u8>> = ["tiny.mcap", "tiny-plain.mcap", "tiny.c3d", "tiny-int.c3d"]
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect();
    let rec = Recording {
        time: vec![0.0, 0.002, 0.004],
        channels: vec![Series {
            name: "j2".into(),
            values: vec![0.1, 0.2, 0.3],
        }],
    };
    let js = Messages::JointStates {
        topic: "/joint_states",
    };
    seeds.push(bag::write::write(&rec, js, 5).unwrap());
    let mut dec = common::C3d::moving(6);
    dec.processor = 85;
    dec.labels = vec!["cup_rim_1", "ball"];
    seeds.push(dec.build());
    seeds
}

/// Values that break careless length arithmetic.
const EXTREMES: [u64; 10] = [
    0,
    1,
    0x7f,
    0xff,
    0x7fff,
    0xffff,
    0x7fff_ffff,
    0xffff_ffff,
    0x7fff_ffff_ffff_ffff,
    u64::MAX,
];

fn mutate(rng: &mut ChaCha8Rng, data: &mut Vec<u8>) {
    for _ in 0..rng.gen_range(1..=3) {
        let len = data.len();
        if len == 0 {
            data.push(rng.gen());
            continue;
        }
        let at = rng.gen_range(0..len);
        match rng.gen_range(0..7) {
            0 => {
                for _ in 0..rng.gen_range(1..=8) {
                    let i = rng.gen_range(0..len);
                    data[i] = rng.gen();
                }
            }
            1 => data[at] ^= 1 << rng.gen_range(0..8),
            2 => data.truncate(at),
            3 => {
                let bytes: Vec<u8> = (0..rng.gen_range(1..=16)).map(|_| rng.gen()).collect();
                data.splice(at..at, bytes);
            }
            4 => {
                let end = (at + rng.gen_range(1..=64)).min(len);
                data.drain(at..end);
            }
            5 => {
                let from = rng.gen_range(0..len);
                let n = rng.gen_range(1..=32).min(len - from).min(len - at);
                let copy = data[from..from + n].to_vec();
                data[at..at + n].copy_from_slice(&copy);
            }
            _ => {
                let value = EXTREMES[rng.gen_range(0..EXTREMES.len())];
                let width = [2usize, 4, 8][rng.gen_range(0..3)];
                let bytes = value.to_le_bytes();
                let n = width.min(len - at);
                data[at..at + n].copy_from_slice(&bytes[..n]);
            }
        }
    }
}

fn check(rec: &Recording) {
    assert_eq!(rec.time.first(), Some(&0.0));
    assert!(rec.time.windows(2).all(|w| w[0] < w[1]));
    for c in &rec.channels {
        assert_eq!(c.values.len(), rec.len());
        assert!(c.values.iter().all(|v| v.is_finite()), "{}", c.name);
    }
}

#[derive(Debug, Default)]
struct Tally {
    ok: usize,
    err: usize,
}

impl Tally {
    fn count<T, E>(&mut self, result: &Result<T, E>) {
        match result {
            Ok(_) => self.ok += 1,
            Err(_) => self.err += 1,
        }
    }
}

#[test]
fn mutated_files_give_results_or_typed_errors() {
    let iterations: usize = std::env::var("RECORDINGS_FUZZ_ITERATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if cfg!(debug_assertions) {
            3_000
        } else {
            1_000_000
        });
    let seed: u64 = std::env::var("RECORDINGS_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(13);
    let seeds = seeds();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let joints = ["j2".to_string()];
    let rim: Vec<String> = vec!["cup_rim_1".into(), "ball".into()];
    let (mut bags, mut captures) = (Tally::default(), Tally::default());
    let started = std::time::Instant::now();
    for _ in 0..iterations {
        let mut data = seeds[rng.gen_range(0..seeds.len())].clone();
        mutate(&mut rng, &mut data);
        if data.starts_with(b"\x89MCAP") {
            bags.count(&bag::topics(&data));
            for topic in ["/joint_states", "/cup_pose", "/cup_tf"] {
                let read = bag::read_topic(&data, topic, None);
                if let Ok(rec) = &read {
                    check(rec);
                }
                bags.count(&read);
            }
            bags.count(&bag::read_topic(&data, "/joint_states", Some(&joints)));
        } else {
            captures.count(&c3d::labels(&data));
            let read = c3d::read_markers(&data, &rim);
            if let Ok(capture) = &read {
                check(&capture.recording);
                assert!(capture.gaps.iter().all(|g| g.seconds <= 0.05 + 1e-9));
            }
            captures.count(&read);
        }
    }
    println!(
        "{iterations} mutated files (seed {seed}) in {:.1} s; bags: {} ok / {} errors, captures: {} ok / {} errors; \
         largest allocation {} bytes",
        started.elapsed().as_secs_f64(),
        bags.ok,
        bags.err,
        captures.ok,
        captures.err,
        LARGEST.load(Ordering::Relaxed)
    );
    // Both outcomes must occur, or the mutations do not reach the decoders.
    assert!(bags.ok > 0 && bags.err > 0, "{bags:?}");
    assert!(captures.ok > 0 && captures.err > 0, "{captures:?}");
}
