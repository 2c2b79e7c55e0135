//! A controller step and a planner step allocate nothing: counted by a global allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use crane_control::controller::{Controller, ControllerConfig};
use crane_control::planner::{Limits, Plan, Planner, Preset};
use crane_control::Measurement;
use crane_model::Workspace;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn controller_and_planner_steps_allocate_nothing() {
    let plan =
        Plan::round_trip(Preset::Fast, 1, 2.0, Limits::default(), &Workspace::default(), 0.01).unwrap();
    let mut planner = Planner::new(plan);
    let mut controller = Controller::new(ControllerConfig::default(), plan.start()).unwrap();
    // The measurement follows the reference with a small swing, so every branch runs
    // (accelerating, constant velocity, re-plan, decelerating, dwell).
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut k = 0u32;
    while !planner.finished() {
        let r = controller.reference();
        let p = planner.step(&r);
        let t = k as f64 * 0.01;
        let m = Measurement {
            x: r[0][0],
            y: r[1][0],
            l: r[2][0],
            theta_x: 0.03 * (6.0 * t).sin(),
            theta_y: 0.02 * (6.0 * t).cos(),
            stale: 0,
        };
        let out = controller.step(&m, &p.command);
        assert!(out.command.iter().all(|v| v.is_finite()));
        k += 1;
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(k > 1000);
    assert_eq!(after - before, 0, "allocations during {k} steps");
}
