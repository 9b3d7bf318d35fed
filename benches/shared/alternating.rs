//! Step costs as the best of alternating blocks: on a shared machine, sequential criterion
//! groups can see different loads, and minima taken side by side, block by block, are the
//! robust figures for a ratio.

use std::hint::black_box;

use fbrms::multibody::Multibody;
use fbrms::sim::trajectory::Trajectory;
use fbrms::Simulation;

/// ns per step of each start, the best of `blocks` rounds in which every start (cloned
/// afresh) runs `steps` steps in turn; which start goes first rotates with the round, so
/// that none always runs in another's wake.
pub fn best_ns_per_step<M: Multibody<NB, NT, NM> + Clone, T: Trajectory<NT> + Clone, const NB: usize, const NT: usize, const NM: usize>(starts: &[&Simulation<M, T, NB, NT, NM>], blocks: usize, steps: usize) -> Vec<f64> {
    let mut best = vec![f64::INFINITY; starts.len()];
    for block in 0..blocks {
        for k in 0..starts.len() {
            let i = (k + block) % starts.len();
            let mut sim = starts[i].clone();
            let t = std::time::Instant::now();
            for _ in 0..steps {
                sim.step().unwrap();
            }
            best[i] = best[i].min(t.elapsed().as_nanos() as f64 / steps as f64);
            black_box(sim.state());
        }
    }
    best
}
