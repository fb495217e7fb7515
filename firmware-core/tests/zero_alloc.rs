//! The 500 Hz path never allocates: a counting global allocator watches 1,500
//! ticks of the 7-DOF coupled policy, with observations fresh, missing and bad.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

#[allow(unsafe_code)]
// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn fifteen_hundred_coupled_ticks_allocate_nothing() {
    let mut policy = core_fixtures::coupled_7dof();
    let mut bad = core_fixtures::perturbed_observation(&policy, 0);
    bad.position[0] = f32::NAN;
    let mut checksum = 0.0f32;
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for t in 0..1500u32 {
        let good = core_fixtures::perturbed_observation(&policy, t);
        let observation = match t % 10 {
            3 => None,
            7 => Some(&bad),
            _ => Some(&good),
        };
        let out = policy.tick(observation);
        checksum += out.desired[6].acceleration;
    }
    policy.reset();
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(checksum.is_finite());
    assert_eq!(after - before, 0, "allocations on the tick path");
}
