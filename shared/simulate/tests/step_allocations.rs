//! A time step allocates nothing (ARCHITECTURE.md, "Architecture invariants"): a counting
//! allocator around the baseline's whole closed-loop circulation as `run_subject` steps it — at
//! the paper-train preset's fixed step (AB2, one substep everywhere), and at fast-train's local
//! time stepping with its settle phase's scheme and the recording phase's plan — and around the
//! viscoelastic wall's step. After a few warm-up steps, every step's allocations are counted on
//! this thread only (other tests of the binary run on threads of their own).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use anatomy::{adult_circulation, Subject, Tables};
use circulation::{plan_time_steps, LocalTimeStepping, Simulation, SimulationSettings, TimeScheme, WallViscosity};
use simulate::{Preset, FAST_BOUNDS, FAST_MAX_SUBSTEPS, FAST_RECORD};

thread_local! {
    /// Allocations (and reallocations) made on this thread.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

struct Counting;

fn count() {
    // During a thread's teardown the counter may be gone: such an allocation is not a step's.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

// SAFETY: every call is forwarded to the system allocator unchanged; the counter touches no
// memory of the allocation and cannot allocate (a const-initialised thread-local Cell).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// Steps `warm_up` times, then `steps` more, and returns the allocations of the latter.
fn allocations_over(simulation: &mut Simulation, warm_up: usize, steps: usize) -> u64 {
    for _ in 0..warm_up {
        simulation.step().unwrap_or_else(|e| panic!("{e}"));
    }
    let before = allocations();
    for _ in 0..steps {
        simulation.step().unwrap_or_else(|e| panic!("{e}"));
    }
    let counted = allocations() - before;
    // The counter sees an allocation (so a zero is the steps', not a counter that is not there).
    let probe = allocations();
    std::hint::black_box(vec![0u8; 64]);
    assert_eq!(allocations(), probe + 1, "the counting allocator is in place");
    counted
}

#[test]
fn a_step_of_the_whole_circulation_at_the_papers_fixed_step_allocates_nothing() {
    let settings = Preset::PaperTrain.settings();
    let network = adult_circulation(&Tables::load().unwrap(), &Subject::baseline(), &settings.mesh).unwrap();
    let mut simulation = Simulation::new(&network, SimulationSettings::new(2e-6, None)).unwrap();
    // 2000 steps: 4 ms, through the heart's and valves' first motions.
    assert_eq!(allocations_over(&mut simulation, 10, 2000), 0);
}

#[test]
fn a_step_with_local_time_stepping_allocates_nothing() {
    let settings = Preset::FastTrain.settings();
    let network = adult_circulation(&Tables::load().unwrap(), &Subject::baseline(), &settings.mesh).unwrap();
    let plan =
        plan_time_steps(&network, &FAST_BOUNDS, FAST_RECORD.scheme, FAST_RECORD.largest_step_s, FAST_MAX_SUBSTEPS)
            .unwrap();
    let local = LocalTimeStepping { bounds: FAST_BOUNDS, max_substeps: FAST_MAX_SUBSTEPS };
    for scheme in [TimeScheme::AdamsBashforth2, TimeScheme::AdamsBashforth3] {
        let mut simulation = Simulation::new(
            &network,
            SimulationSettings::new(plan.time_step_s, None).with_time_scheme(scheme).with_local_time_stepping(local),
        )
        .unwrap();
        // Half a second of a beat at fast mode's step: the ejection, the valves' closures.
        let steps = (0.5 / plan.time_step_s) as usize;
        assert_eq!(allocations_over(&mut simulation, 10, steps), 0, "{scheme:?}");
    }
}

#[test]
fn a_step_with_the_viscoelastic_wall_allocates_nothing() {
    let settings = Preset::PaperTrain.settings();
    let mut network = adult_circulation(&Tables::load().unwrap(), &Subject::baseline(), &settings.mesh).unwrap();
    for segment in network.segments.iter_mut().take(10) {
        segment.wall_viscosity = Some(WallViscosity::MYNARD_SMOLICH_2015);
    }
    let mut simulation = Simulation::new(&network, SimulationSettings::new(2e-6, None)).unwrap();
    assert_eq!(allocations_over(&mut simulation, 10, 500), 0);
}
