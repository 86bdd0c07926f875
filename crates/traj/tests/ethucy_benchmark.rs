//! The ETH/UCY protocol check on `shared/data/ethucy` (Social-GAN split).

use std::path::PathBuf;

use gazenav_traj::ethucy::{load_split, Split, WindowConfig};
use gazenav_traj::{benchmark, ConstantVelocity, Linear, SCENES};

fn data() -> PathBuf {
    gazenav_testkit::shared_data!("ethucy")
}

#[test]
fn sgan_window_counts_match_readme() {
    // README table: SGAN loader windows / pedestrian-trajectories per test scene.
    let expected = [
        (70, 181),
        (301, 1053),
        (947, 24334),
        (602, 2253),
        (921, 5833),
    ];
    for (scene, (nw, nt)) in SCENES.iter().zip(expected) {
        let w = load_split(&data(), scene, Split::Test, &WindowConfig::default()).unwrap();
        let t: usize = w.iter().map(gazenav_traj::Window::len).sum();
        assert_eq!((w.len(), t), (nw, nt), "{scene}");
    }
    // Without the min-ped filter.
    let nofilter = [364, 1197, 24334, 2356, 5910];
    let cfg = WindowConfig {
        min_ped: 0,
        ..WindowConfig::default()
    };
    for (scene, nt) in SCENES.iter().zip(nofilter) {
        let w = load_split(&data(), scene, Split::Test, &cfg).unwrap();
        assert_eq!(
            w.iter().map(gazenav_traj::Window::len).sum::<usize>(),
            nt,
            "{scene}"
        );
    }
}

#[test]
fn constant_velocity_reproduces_published_numbers() {
    let r = benchmark(&data(), &SCENES, &mut ConstantVelocity).unwrap();
    let expected = [
        (0.995, 2.234),
        (0.323, 0.617),
        (0.524, 1.165),
        (0.431, 0.960),
        (0.326, 0.728),
    ];
    for (f, (a, d)) in r.folds.iter().zip(expected) {
        println!("cv {}: ADE {:.4} FDE {:.4}", f.name, f.ade, f.fde);
        assert!(
            (f.ade - a).abs() <= 0.005 && (f.fde - d).abs() <= 0.005,
            "{}: {} {} vs {a} {d}",
            f.name,
            f.ade,
            f.fde
        );
    }
    println!("cv mean: ADE {:.4} FDE {:.4}", r.mean.ade, r.mean.fde);
    assert!((r.mean.ade - 0.520).abs() <= 0.005 && (r.mean.fde - 1.141).abs() <= 0.005);
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["folds"].as_array().unwrap().len(), 5);
    assert_eq!(
        json["folds"][0]
            .as_object()
            .unwrap()
            .keys()
            .collect::<Vec<_>>(),
        ["ade", "fde", "name"]
    );
    assert!(json["mean"]["ade"].is_number() && json["mean"]["fde"].is_number());
}

#[test]
fn linear_baseline_runs_on_all_folds() {
    let r = benchmark(&data(), &SCENES, &mut Linear).unwrap();
    for f in &r.folds {
        println!("linear {}: ADE {:.4} FDE {:.4}", f.name, f.ade, f.fde);
        assert!(f.ade.is_finite() && f.ade > 0.1 && f.ade < 2.0 && f.fde > f.ade);
    }
    println!("linear mean: ADE {:.4} FDE {:.4}", r.mean.ade, r.mean.fde);
}

#[test]
fn command_logic_single_fold_and_bad_fold() {
    use gazenav_traj::{eval_baseline, Baseline};
    let r = eval_baseline(&data(), Baseline::Cv, "hotel").unwrap();
    assert_eq!(r.folds.len(), 1);
    assert_eq!(r.folds[0].name, "hotel");
    assert_eq!(r.mean.ade, r.folds[0].ade);
    let e = eval_baseline(&data(), Baseline::Linear, "mars")
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown scene \"mars\""), "{e}");
    let e = eval_baseline("/nonexistent".as_ref(), Baseline::Cv, "eth")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("/nonexistent/eth/test: ") && !e.contains("no .txt trajectory files"),
        "{e}"
    );
}
