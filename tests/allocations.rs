//! Memory, measured by a counting global allocator: the hot loop allocates nothing per step
//! (what it allocates grows with the output samples, not with the steps), and the peak memory
//! of a built and running scene grows by a bounded amount per debris particle and per thread
//! element (the numbers are printed; docs/performance.md quotes them).

use snare::simulation::Simulation;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(live, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        let live = LIVE.fetch_add(new_size, Ordering::Relaxed) + new_size;
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        PEAK.fetch_max(live - layout.size().min(live), Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The counters are global: one measurement at a time.
static SERIAL: Mutex<()> = Mutex::new(());

/// The paper's capture scene with the cloud at 4 m (contact from 0.23 s), cut at 0.33 s.
fn capture() -> String {
    std::fs::read_to_string("scenes/paper_capture.ron")
        .unwrap()
        .replace("distance: 5.0", "distance: 4.0")
        .replace("duration: 1.2", "duration: 0.33")
}

/// The allocations and the steps between the output samples of `window` (s) of a run of
/// `text`, counted from inside the observer, which allocates nothing itself.
fn allocations_in(text: &str, window: std::ops::RangeInclusive<f64>) -> (usize, usize) {
    let mut sim = Simulation::from_ron_str(text, "allocations").unwrap();
    let (mut first, mut last) = (None, (0, 0));
    sim.run_with(&mut |s| {
        if window.contains(&s.row[0]) {
            let now = (ALLOCATIONS.load(Ordering::Relaxed), s.step);
            first.get_or_insert(now);
            last = now;
        }
    })
    .unwrap();
    let first = first.unwrap();
    (last.0 - first.0, last.1 - first.1)
}

/// While the net wraps the cloud (broadphase searches, contact buffers, parallel stages all
/// active), stepping allocates nothing: between the output samples of 0.26–0.32 s (6,000
/// steps) the only allocations are the samples' own (a time-series row each, amortized
/// growth of the sample lists, the critical-step refreshes and the trees' re-optimization:
/// measured 3.6 per sample, 0.036 per step), where anything allocating in every step would give
/// at least 1 per step.
#[test]
fn stepping_allocates_nothing_per_step() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (allocations, steps) = allocations_in(&capture(), 0.26..=0.32);
    let samples = steps / 100;
    let per_step = allocations as f64 / steps as f64;
    println!(
        "allocations: {allocations} in {steps} steps ({samples} output samples): \
         {per_step:.4} per step"
    );
    assert!(per_step < 0.1, "{per_step} allocations per step");
}

/// The same while the net wraps a rigid cylinder (`scenes/net_cylinder.ron`, 0.40–0.45 s:
/// the bodies' parallel contact search and its buffers, up to tens of contact points a step):
/// measured 0.028 per step, the samples' own.
#[test]
fn stepping_round_a_rigid_body_allocates_nothing_per_step() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let text = std::fs::read_to_string("scenes/net_cylinder.ron")
        .unwrap()
        .replace("duration: 1.0", "duration: 0.45");
    let (allocations, steps) = allocations_in(&text, 0.40..=0.45);
    let per_step = allocations as f64 / steps as f64;
    println!(
        "allocations round the cylinder: {allocations} in {steps} steps: {per_step:.4} per step"
    );
    assert!(per_step < 0.1, "{per_step} allocations per step");
}

/// Peak memory per particle and per element, from the difference of two scene sizes (so the
/// fixed costs cancel): built, estimated and run for 20 steps.
#[test]
fn peak_memory_per_particle_and_per_element() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let peak = |text: &str| {
        PEAK.store(LIVE.load(Ordering::Relaxed), Ordering::Relaxed);
        let base = LIVE.load(Ordering::Relaxed);
        let mut sim = Simulation::from_ron_str(text, "memory").unwrap();
        sim.run().unwrap();
        PEAK.load(Ordering::Relaxed) - base
    };
    let cloud = |rows: usize| {
        format!(
            r#"Scene(
                name: "cloud",
                debris: Some(DebrisSpec(cloud: lattice(layers: 10, rows: {rows}, columns: 20,
                    spacing: 0.31, layer_spacing: 0.31, distance: 0.0), radius: 0.15, mass: 0.1)),
                contact: ContactSpec(penalty: 1e6),
                solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: 1e-5, duration: 2e-4, output_every: 10)),
            )"#
        )
    };
    let (small, large) = (peak(&cloud(10)), peak(&cloud(20)));
    let per_particle = (large - small) as f64 / 2_000.0;
    let thread = |elements: usize| {
        format!(
            r#"Scene(
                name: "thread",
                thread: ThreadModel(section: circular(young: 1e9, diameter: 0.002, density: 1440.0)),
                threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: (10.0, 0.0, 0.0), elements: {elements})],
                solver: dynamic(DynamicSolver(integrator: generalized_alpha(rho_inf: 0.8), dt: 1e-4, duration: 2e-3, output_every: 10)),
            )"#
        )
    };
    let (short, long) = (peak(&thread(1_000)), peak(&thread(2_000)));
    let per_element = (long - short) as f64 / 1_000.0;
    println!(
        "peak memory: {per_particle:.0} B per particle (explicit, contact), {per_element:.0} B per \
         element (implicit: the Newton matrix and its factor included)"
    );
    assert!(
        per_particle > 0.0 && per_particle < 4_096.0,
        "{per_particle}"
    );
    assert!(per_element > 0.0 && per_element < 65_536.0, "{per_element}");
}
