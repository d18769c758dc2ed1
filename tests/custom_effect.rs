//! The custom-effect example (a drifting load-cell zero, `examples/load_cell_drift.rs`)
//! runs, and diagnose finds the drift it hides, beside the catalogue's constant
//! `load-cell-offset`, and nothing when there is none.

#[path = "../examples/load_cell_drift.rs"]
#[allow(dead_code)]
mod example;

#[test]
fn a_registered_custom_effect_is_found_and_recovered() {
    // 0.004 N/s is about 0.8 N by the end of a 200 s log, -0.006 N/s about -1.2 N
    for (seed, rate) in [(3u64, 0.004), (11, -0.006)] {
        let d = example::demo(rate, seed).unwrap();
        assert_eq!(
            d.recommended.as_deref(),
            Some("load-cell-drift"),
            "seed {seed}: {}",
            d.verdict
        );
        let c = d
            .candidates
            .iter()
            .find(|c| c.effect == "load-cell-drift")
            .unwrap();
        let r = c.parameters["r"].value;
        // The slope is pinned by thousands of samples over 200 s at 0.05 N noise (its
        // standard error is about 0.05 / (sqrt(N) x 60 s), 1e-5 N/s): within 2 %.
        assert!(
            (r - rate).abs() < 0.02 * rate.abs(),
            "seed {seed}: r {r} against {rate}"
        );
        assert!(
            c.rmse.force_n < 1.2 * d.noise_floor.force_n,
            "seed {seed}: {} against {}",
            c.rmse.force_n,
            d.noise_floor.force_n
        );
    }
}

#[test]
fn without_a_drift_nothing_is_recommended() {
    let d = example::demo(0.0, 5).unwrap();
    assert_eq!(d.recommended, None, "{}", d.verdict);
}
