//! Runs in SIMD lanes (issue 22): a batch's runs against the same runs
//! alone. The issue bounds the difference by 1e-9 of each probe's peak; a
//! lane runs the scalar solve's operations in the scalar order on the
//! lane's own factors (`kernel/lanes.rs`), so the tests hold every sample
//! to the bit, which is stronger.

use phonate_api::batch::{simulate_batch, Lanes};
use phonate_api::run::{simulate, RunControl, RunOutput};
use phonate_api::sweep::{Axis, Metrics, Parallel, SweepPlan};
use phonate_api::Error;
use phonate_core::{Graph, LoadOptions};
use phonate_tests::*;

/// `graphs/NAME` cut to `duration_s` (long enough for every graph's onset and
/// its first contour changes, short enough for 17 graphs × 3 batches).
fn graph(name: &str, duration_s: f64, sets: &[(&str, &str)]) -> Graph {
    phonate_nodes::link();
    let opts = LoadOptions { sets: sets.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect(), duration_s: Some(duration_s), ..Default::default() };
    Graph::load(&graph_path(name), &opts).unwrap()
}

/// Every sample of every probe equal to the bit (or the same error).
fn assert_same(got: &Result<RunOutput, Error>, want: &Result<RunOutput, Error>, what: &str) {
    match (got, want) {
        (Ok(a), Ok(b)) => {
            assert_eq!(a.probes.len(), b.probes.len(), "{what}");
            for (pa, pb) in a.probes.iter().zip(&b.probes) {
                assert_eq!(pa.3.len(), pb.3.len(), "{what}: {}", pa.0);
                let same = pa.3.iter().zip(&pb.3).all(|(x, y)| x.to_bits() == y.to_bits());
                let peak = pb.3.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let worst = pa.3.iter().zip(&pb.3).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
                assert!(same, "{what}: probe {} differs by {:.3e} of its peak", pa.0, worst / peak.max(f64::MIN_POSITIVE));
            }
            assert_eq!(a.newton_iterations, b.newton_iterations, "{what}");
        }
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{what}"),
        (a, b) => panic!("{what}: batch {:?} against alone {:?}", a.as_ref().err().map(|e| e.to_string()), b.as_ref().err().map(|e| e.to_string())),
    }
}

#[test]
fn when_every_graph_runs_in_a_batch_expect_the_samples_of_the_run_alone() {
    // Each graph shares its batch with other graphs' variants (another
    // structure: those lanes solve by themselves) and with itself on the
    // general path (no fast path: a lane that never takes the lanes' solve).
    let mut names: Vec<String> = std::fs::read_dir(repo_root().join("graphs")).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).filter(|n| n.ends_with(".ron")).collect();
    names.sort();
    assert!(names.len() >= 17, "{names:?}");
    for name in &names {
        let g = graph(name, 0.3, &[]);
        let mut general = graph(name, 0.3, &[]);
        general.solver.fast_path = false;
        let other = graph("two_mass_a.ron", 0.3, &[("glottis.tension_q", "1.2")]);
        let vowel = graph("vowel_a_tract.ron", 0.3, &[("glottis.f0_scale", "1.3")]);
        let alone = simulate(&g, RunControl::default());
        let alone_general = simulate(&general, RunControl::default());
        let four = simulate_batch::<4>(&[&g, &other, &general, &g], None);
        assert_same(&four[0], &alone, &format!("{name}, lane 0 of 4"));
        assert_same(&four[2], &alone_general, &format!("{name} without the fast path, lane 2 of 4"));
        assert_same(&four[3], &alone, &format!("{name}, lane 3 of 4"));
        let eight = simulate_batch::<8>(&[&vowel, &g, &g, &other, &g, &g, &general, &g], None);
        for lane in [1, 2, 4, 5, 7] {
            assert_same(&eight[lane], &alone, &format!("{name}, lane {lane} of 8"));
        }
        assert_same(&eight[6], &alone_general, &format!("{name} without the fast path, lane 6 of 8"));
    }
}

/// The metrics of a sweep's rows without the wall time, which a batch's
/// runs share (the per-voice cost) and which no two runs repeat.
fn rows_without_time(rows: Vec<Result<Metrics, String>>) -> Vec<Result<Metrics, String>> {
    rows.into_iter().map(|r| r.map(|m| m.into_iter().filter(|(k, _)| k != "wall_time_s" && k != "realtime_factor").collect())).collect()
}

fn sweep_rows(plan: &SweepPlan, lanes: Lanes, jobs: usize) -> Vec<Result<Metrics, String>> {
    let combos = plan.combinations();
    let todo: Vec<usize> = (0..combos.len()).collect();
    let rows = std::sync::Mutex::new(vec![None; combos.len()]);
    let stop = std::sync::atomic::AtomicBool::new(false);
    plan.run_rows(&combos, &todo, Parallel { jobs: Some(jobs), lanes }, &stop, None, |i, r| rows.lock().unwrap()[i] = Some(r)).unwrap();
    rows_without_time(rows.into_inner().unwrap().into_iter().map(|r| r.expect("every row ran")).collect())
}

fn plan(axes: Vec<Axis>, duration_s: f64) -> SweepPlan {
    phonate_nodes::link();
    SweepPlan { graph: graph_path("two_mass_a.ron"), fixed: vec![], axes, controls: vec![], sample_rate_hz: None, duration_s: Some(duration_s) }
}

#[test]
fn when_a_64_run_sweep_runs_in_lanes_expect_its_rows_whatever_the_lanes_and_jobs() {
    // two_mass_a over tension × lung pressure (8 × 8): the rows of 1, 4 and
    // 8 lanes on one or two jobs, the voice measures (f0, open quotient,
    // peaks) included, are the same numbers.
    let axes = vec![
        Axis { path: "glottis.tension_q".into(), values: (0..8).map(|i| 0.8 + 0.1 * i as f64).collect() },
        Axis { path: "lungs.pressure_cmh2o".into(), values: (0..8).map(|i| 5.0 + 1.0 * i as f64).collect() },
    ];
    let p = plan(axes, 0.1);
    let one = sweep_rows(&p, Lanes::One, 1);
    assert_eq!(one.len(), 64);
    assert!(one.iter().all(|r| r.is_ok()), "every run of the grid oscillates or rests without failing");
    assert_eq!(sweep_rows(&p, Lanes::Four, 1), one, "4 lanes");
    assert_eq!(sweep_rows(&p, Lanes::Eight, 2), one, "8 lanes on 2 jobs");
}

#[test]
fn when_some_runs_of_a_batch_diverge_expect_the_other_rows_unchanged() {
    // A lung pressure of 1e306 cm H2O overflows f64 at the first step (the
    // run fails with its own message); the runs beside it in its batches
    // give the rows of a sweep without them.
    let with = plan(vec![Axis { path: "lungs.pressure_cmh2o".into(), values: vec![6.0, 1e306, 8.0, 7.0, 1e306, 9.0, 10.0, 5.0, 7.5] }], 0.05);
    let without = plan(vec![Axis { path: "lungs.pressure_cmh2o".into(), values: vec![6.0, 8.0, 7.0, 9.0, 10.0, 5.0, 7.5] }], 0.05);
    let alone = sweep_rows(&with, Lanes::One, 1);
    let clean = sweep_rows(&without, Lanes::One, 1);
    for lanes in [Lanes::Four, Lanes::Eight] {
        let rows = sweep_rows(&with, lanes, 1);
        assert_eq!(rows, alone, "{lanes:?}: failed rows carry the message of the run alone");
        let kept: Vec<_> = rows.iter().enumerate().filter(|(i, _)| *i != 1 && *i != 4).map(|(_, r)| r.clone()).collect();
        assert_eq!(kept, clean, "{lanes:?}");
        for i in [1, 4] {
            assert!(rows[i].as_ref().is_err_and(|e| e.contains("lungs.out")), "{:?}", rows[i]);
        }
    }
}

#[test]
fn when_variants_of_one_graph_share_a_batch_expect_their_solves_in_the_lanes() {
    // The agreement above would also hold if no lane ever used the batch's
    // solve; here every lane-step must, but those whose lane's factors
    // changed at that step (the first, the fast path's new reference
    // points), and at least 99% of them.
    use phonate_core::circuit::Circuit;
    use phonate_core::transient::batch::Batch;
    use phonate_core::transient::Transient;
    for (name, path) in [("vowel_a_tract.ron", "glottis.f0_scale"), ("two_mass_a.ron", "glottis.tension_q")] {
        let lanes = (0..8).map(|i| Transient::new(Circuit::build(&graph(name, 0.1, &[(path, &format!("{:?}", 0.8 + 0.1 * i as f64))])).unwrap()).unwrap()).collect();
        let mut batch = Batch::<8>::new(lanes);
        let steps = 4410;
        for _ in 0..steps {
            batch.step();
        }
        let changes: u64 = (0..8).map(|i| batch.lane(i).main_factor_changes()).sum();
        let total = 8 * steps as u64;
        println!("{name}: {} of {total} lane-steps in the lanes, {changes} factor changes", batch.lane_solves());
        assert!(batch.lane_solves() + changes >= total, "{name}: {} of {total} with {changes} factor changes", batch.lane_solves());
        assert!(batch.lane_solves() as f64 >= 0.99 * total as f64, "{name}: {} of {total}", batch.lane_solves());
    }
}

#[test]
fn when_a_linear_lane_leaves_the_batch_expect_its_own_state_to_go_on_as_the_run_alone() {
    // A linear lane keeps its history and solution in the batch while it
    // steps there; retired early, failed, or taken back at the end, it gets
    // them back: its x then equals the run alone's at the same step, and
    // stepped on by itself its probes stay the run alone's, to the bit. Lane
    // 2 diverges at its first step with flow (its source scaled by 1e300)
    // and reports what the run alone reports.
    use phonate_core::circuit::Circuit;
    use phonate_core::transient::batch::{Batch, LaneState};
    use phonate_core::transient::Transient;
    let sets = |i: usize| -> Vec<(&'static str, String)> {
        let mut v = vec![("glottis.f0_scale", format!("{:?}", 0.8 + 0.1 * i as f64))];
        if i == 2 {
            v.push(("glottis.amplitude_scale", "1e300".into()));
        }
        v
    };
    let make = |i: usize| {
        let s = sets(i);
        let s: Vec<(&str, &str)> = s.iter().map(|(a, b)| (*a, b.as_str())).collect();
        Transient::new(Circuit::build(&graph("vowel_a_tract.ron", 0.2, &s)).unwrap()).unwrap()
    };
    let retire_at = [1000, 3000, 3000, 1500];
    let mut batch = Batch::<4>::new((0..4).map(make).collect());
    for k in 0..3000 {
        batch.step();
        for (i, &r) in retire_at.iter().enumerate() {
            if k + 1 == r {
                batch.retire(i);
            }
        }
    }
    let (lanes, states) = batch.into_lanes();
    for (i, (mut lane, state)) in lanes.into_iter().zip(states).enumerate() {
        let mut alone = make(i);
        let mut failed = None;
        for _ in 0..retire_at[i] {
            if let Err(e) = alone.step() {
                failed = Some(e.to_string());
                break;
            }
        }
        if i == 2 {
            let LaneState::Failed(e) = state else { panic!("lane 2 diverges: {state:?}") };
            assert_eq!(Some(e.to_string()), failed, "lane 2's error is the run alone's");
            assert!(e.to_string().contains("`glottis.out` and `tract.in`"), "{e}");
            continue;
        }
        assert!(failed.is_none() && !matches!(state, LaneState::Failed(_)), "lane {i}");
        assert_eq!(lane.steps_done(), alone.steps_done(), "lane {i}");
        assert!(lane.x().iter().zip(alone.x()).all(|(a, b)| a.to_bits() == b.to_bits()), "lane {i}: x at its last step");
        for k in 0..500 {
            lane.step().unwrap();
            alone.step().unwrap();
            let same = lane.probe_values().iter().zip(alone.probe_values()).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "lane {i}, {k} steps after the batch");
        }
    }
}

#[test]
fn when_lanes_is_not_auto_1_4_or_8_expect_exit_2_naming_it() {
    let dir = scratch("lanes_bad");
    let g = graph_path("two_mass_a.ron");
    for bad in ["3", "0", "eight", ""] {
        let (code, _, err) = cli(&["sweep", g.to_str().unwrap(), "--set", "glottis.tension_q=0.8:1.0:0.2", "--out", dir.join("out").to_str().unwrap(), "--lanes", bad]);
        assert_eq!(code, 2, "--lanes {bad:?}: {err}");
        assert!(err.contains("--lanes") && err.contains("auto, 1, 4 or 8"), "{err}");
    }
}
