//! `World::step` and `World::set_command` allocate nothing (a counting global allocator, per
//! thread so that parallel tests do not disturb each other).

use smcspo_core::model;
use smcspo_core::sim::{Case, Integrator, PerJoint, Start, World};

/// The paper's arm at home (params/scenarios/*.yaml).
const HOME: [f64; 3] = [
    -std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_4,
];

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

#[test]
fn stepping_allocates_nothing() {
    let path = smcspo_core::data::source_dir().join("urdf/dual_arm.urdf");
    let m = model::load_file(
        &path,
        &[("left", "left_ee"), ("right", "right_ee")],
        model::GRAVITY,
    )
    .unwrap();
    for (case, integrator) in [
        (Case::IIForce, Integrator::Rk4),
        (Case::III, Integrator::Rk4),
        (Case::III, Integrator::SemiImplicit),
    ] {
        let mut p = smcspo_core::scenario::preset_sim(case).unwrap();
        p.integrator = integrator;
        if case == Case::IIForce {
            p.external[0].start = Start::Time { time_s: 0.0 };
        }
        if case == Case::III {
            // The plant models' paths too: lag, ripple, quantization, white noise, friction.
            p.actuator.time_constant_s = PerJoint::Scalar(0.005);
            p.actuator.ripple.amplitude = PerJoint::Scalar(0.01);
            p.encoder.counts_per_turn = Some(1 << 17);
            p.encoder.white_noise_rad = 1e-5;
            p.friction.stribeck = PerJoint::Scalar(0.02);
        }
        let mut w = World::new(m.clone(), p).unwrap();
        // Overlapping pads so that the contact path runs too.
        let r = 42f64.to_radians();
        let arm = [HOME[0] + r, HOME[1] - r, HOME[2]];
        let q = [arm, arm].concat();
        w.set_state(&q, &[0.0; 6]).unwrap();
        let mut tau = [0.0; 6];
        let before = allocations();
        for k in 0..3000 {
            tau[0] = 0.2 * (k as f64 * 0.01).sin();
            w.set_command(&tau).unwrap();
            w.step().unwrap();
            let _ = (w.truth(), w.measured_positions(), w.time());
        }
        assert_eq!(
            allocations() - before,
            0,
            "{case:?} {integrator:?} allocated"
        );
    }
    // The counter does count.
    let before = allocations();
    let v: Vec<u8> = Vec::with_capacity(16);
    assert_eq!(allocations() - before, 1);
    drop(v);
}
