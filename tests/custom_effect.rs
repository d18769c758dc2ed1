//! The custom-effect example (a load-cell offset, `examples/load_cell_offset.rs`) runs,
//! and diagnose finds the offset it hides and nothing when there is none.

#[path = "../examples/load_cell_offset.rs"]
#[allow(dead_code)]
mod example;

#[test]
fn a_registered_custom_effect_is_found_and_recovered() {
    for (seed, offset) in [(3u64, 0.6), (11, -1.1)] {
        let d = example::demo(offset, seed).unwrap();
        assert_eq!(
            d.recommended.as_deref(),
            Some("load-cell-offset"),
            "seed {seed}: {}",
            d.verdict
        );
        let c = d
            .candidates
            .iter()
            .find(|c| c.effect == "load-cell-offset")
            .unwrap();
        let f = c.parameters["F_off"].value;
        // The offset is pinned by tens of thousands of samples at 0.05 N noise: within 2 %.
        assert!(
            (f - offset).abs() < 0.02 * offset.abs(),
            "seed {seed}: F_off {f} against {offset}"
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
fn without_an_offset_nothing_is_recommended() {
    let d = example::demo(0.0, 5).unwrap();
    assert_eq!(d.recommended, None, "{}", d.verdict);
}
