//! The step loop allocates nothing: a counting global allocator sees the same number of
//! allocations for a run of 2 s and a run of 8 s (set-up allocates, the steps do not),
//! with and without a time series (whose buffers are sized before the loop). Only the
//! test's own thread is counted: the test harness's threads allocate when they will
//! (which once made about one run in thirty differ by four allocations).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use stickslip_dynamics::{BitLaw, DriveMode, Model, Options, RgdStart, Simulation, TopDrive, simulate};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted.
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTED.try_with(Cell::get).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations(model: &Model, duration_s: f64, options: Options) -> usize {
    let sim = Simulation::fixed(duration_s, 1e-3, 1.0, 20);
    COUNTED.set(true);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let run = simulate(model, &sim, options).unwrap();
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTED.set(false);
    drop(run);
    after - before
}

#[test]
fn the_step_loop_allocates_nothing() {
    let mut stribeck = Model::default();
    stribeck.bit.law = BitLaw::Stribeck;
    let mut no_axial = Model::default();
    no_axial.axial.enabled = false;
    let pi = TopDrive { mode: DriveMode::Pi, ..TopDrive::default() };
    let drive = Model { top_drive: pi.clone(), ..Model::default() };
    // A limit the drive reaches: the saturated step allocates nothing either.
    let saturating = Model { top_drive: TopDrive { torque_limit_nm: 4000.0, ..pi }, ..Model::default() };
    let mut rgd =
        Model { top_drive: TopDrive { mode: DriveMode::Pi, ..TopDrive::default() }, ..Model::default() };
    rgd.bit.law = BitLaw::Rgd;
    let mut rgd_off = rgd.clone();
    rgd_off.axial.enabled = false;
    let mut rgd_steady = rgd.clone();
    rgd_steady.bit.rgd.start = RgdStart::Steady;
    for (m, model) in
        [Model::default(), stribeck, no_axial, drive, saturating, rgd, rgd_off, rgd_steady].iter().enumerate()
    {
        for options in [Options::default(), Options { timeseries_every: Some(3) }] {
            let short = allocations(model, 2.0, options);
            let long = allocations(model, 8.0, options);
            assert!(short > 0, "the counter saw none of the set-up's allocations");
            assert_eq!(
                short, long,
                "model {m}, {options:?}: a run of 8 s allocated {long} times, one of 2 s {short} times"
            );
        }
    }
}
