//! The memory budget (`--max-memory`): a bake whose estimated peak exceeds
//! it is refused with the estimate, the budget and what to lower, exit 1 and
//! nothing written, both before the first object (map-driven parts) and
//! before an object's plan (its sampled size); `--report` gives the estimate
//! against the measured peak.

mod common;

use std::path::Path;

use common::{bake_cpu as bake, shared, stderr};

fn assert_refused(o: &std::process::Output, out: &Path, budget: &str, part: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    for needle in [
        "needs about",
        budget,
        part,
        "stanford-dragon-vcg-23k.glb",
        "lower",
    ] {
        assert!(err.contains(needle), "no {needle:?} in:\n{err}");
    }
    assert!(!out.exists(), "a refused bake wrote {}", out.display());
}

#[test]
fn a_map_too_big_for_the_budget_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let input = shared("stanford-dragon-vcg-23k/stanford-dragon-vcg-23k.glb");
    // An 8192² map's G-buffer alone is 25 B × 64 Mi texels = 1.6 GiB.
    let o = bake(&input, &out, &["--size", "8192", "--max-memory", "512M"]);
    assert_refused(&o, &out, "512.00 MiB (the limit given)", "g-buffer");
}

#[test]
fn a_plan_too_big_for_the_budget_is_refused_before_it_is_built() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let input = shared("stanford-dragon-vcg-23k/stanford-dragon-vcg-23k.glb");
    // At 1024², with the sum in every tile (no tile sliced instead, so the
    // plan holds them all), the estimate without the plan is about 52 MiB
    // and with the sampled plan about 130 MiB (docs/performance.md): 90M
    // passes the first check and fails the second.
    let o = bake(
        &input,
        &out,
        &[
            "--size",
            "1024",
            "--overlap-planes",
            "0",
            "--max-memory",
            "90M",
        ],
    );
    assert_refused(&o, &out, "90.00 MiB", "plan");
}

#[test]
fn the_report_gives_the_estimate_against_the_measured_peak() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let report = dir.path().join("report.json");
    let input = shared("stanford-dragon-vcg-23k/stanford-dragon-vcg-23k.glb");
    let o = bake(
        &input,
        &out,
        &["--size", "256", "--report", report.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let m = &r["files"][0]["memory"];
    assert!(m["budget_bytes"].as_u64().unwrap() > 0, "{m}");
    assert_eq!(m["budget_explicit"], false);
    let (e, p) = (
        m["estimate_bytes"].as_u64().unwrap(),
        m["peak_resident_bytes"].as_u64().unwrap(),
    );
    let ratio = m["estimate_over_peak"].as_f64().unwrap();
    assert!((ratio - e as f64 / p as f64).abs() < 1e-9);
    // The bar: within 25% of the measured peak.
    assert!(
        (0.75..=1.25).contains(&ratio),
        "estimate {e} peak {p}: {ratio}"
    );
}

#[test]
fn max_memory_none_skips_the_check_and_bad_sizes_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let input = shared("stanford-bunny-lowres/stanford-bunny-lowres.glb");
    let o = bake(
        &input,
        &dir.path().join("a"),
        &["--size", "64", "--max-memory", "none"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for bad in ["lots", "0", "8X"] {
        let o = bake(&input, &dir.path().join("b"), &["--max-memory", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("not a memory size"), "{}", stderr(&o));
    }
}
