//! The paper's example in an imperfect world (world_node/src/imperfect.rs), lockstep at 100 Hz:
//! noise on every relative pose and GPS fix (1 cm, 0.5°), 10 % of the sensor messages lost,
//! 20 ms added sense → act latency — no divergence, and the summary reports what was applied.
//! The full table over noise × loss × latency is tools/faults_table.sh.

use std::time::Duration;

use formation_tests::*;

#[test]
fn noise_loss_and_latency_do_not_diverge() {
    let dir = tempfile::Builder::new().prefix("formation-imperfect-").tempdir().unwrap();
    let out = dir.path().join("run");
    let yaw = 0.5f64.to_radians().to_string();
    let params = [
        "noise_pos:=0.01".to_string(),
        format!("noise_yaw:={yaw}"),
        "loss:=0.1".into(),
        "latency:=0.02".into(),
        "noise_seed:=3".into(),
    ];
    let mut args = vec!["--mode", "lockstep", "--rate", "100", "--seed", "7", "--duration", "20"];
    for x in &params {
        args.extend(["--world-param", x.as_str()]);
    }
    let got = run_example(&out, 41, &args, Duration::from_secs(600)).unwrap();
    let imp = &got["imperfections"];
    eprintln!("imperfect world: {got}");
    assert_eq!(num(imp, &["loss"]).unwrap(), 0.1, "{imp}");
    assert_eq!(num(imp, &["latency"]).unwrap(), 0.02, "{imp}");
    let lost = num(imp, &["counters", "lost"]).unwrap();
    let delivered = num(imp, &["counters", "delivered"]).unwrap();
    let rate = lost / (lost + delivered);
    // 16 sensor messages per tick, 2001 ticks: binomial, 5 standard deviations
    let n = lost + delivered;
    assert!((rate - 0.1).abs() < 5.0 * (0.09 / n).sqrt(), "lost {lost} of {n}");
    let e10 = num(&got, &["error_at", "10"]).unwrap();
    let e20 = num(&got, &["error_at", "20"]).unwrap();
    eprintln!("error at 10 s {e10:.3e}, at 20 s {e20:.3e}");
    assert!(e20.is_finite() && e20 < 0.1 && e10 < 0.2, "diverged: error at 10 s {e10:.3e}, 20 s {e20:.3e}");
    // and the noise shows: a perfect world is at ~1.6e-3 here; 1 cm of noise cannot do better than ~1e-3
    assert!(e20 > 1e-4, "the noise had no effect: {e20:.3e}");
}
