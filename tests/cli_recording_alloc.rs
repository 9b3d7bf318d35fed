//! Recording while simulating allocates nothing: the recorder's rows are reserved up
//! front. Same counting allocator as `alloc_free.rs` (per thread, switched on around the
//! code under test), in its own binary because a global allocator is per binary.


use fbrms::sim::recorder::Recorder;
use fbrms::multibody::planar;
use fbrms::sim::scenario;
use fbrms::{Law, RunParams};

#[path = "common/counting_allocator.rs"]
mod counting_allocator;
use counting_allocator::allocations_in;

#[test]
fn the_counter_sees_allocations() {
    let (n, v) = allocations_in(|| vec![1.0f64; 100]);
    assert!(n >= 1 && v.len() == 100, "the counting allocator is blind");
}

#[test]
fn recording_a_run_allocates_nothing() {
    let params = RunParams { duration: 3.0, ..RunParams::default() };
    for law in Law::ALL {
        let mut sim = scenario::tracking::<planar::Model<3>, 3, 2, 3>(&params, law, scenario::sim_config(&params)).unwrap();
        let mut recorder = Recorder::new(sim.model(), 0.0, params.duration, 0.01).unwrap();
        let mut progress = 0.0;
        let (n, result) = allocations_in(|| {
            recorder.observe(&sim);
            sim.run_until(params.duration, |s| {
                recorder.observe(s);
                progress = s.time() / params.duration;
            })
        });
        result.unwrap();
        assert_eq!(n, 0, "{law}: {n} allocations while recording");
        assert_eq!(recorder.rows().len(), 301);
        assert_eq!(progress, 1.0);
    }
}
