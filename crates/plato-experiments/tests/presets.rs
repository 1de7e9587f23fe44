//! Every preset loads and validates at both scales, with the paper's protocol.

use plato_algos::Method;
use plato_experiments::{PRESETS, Scale, load_preset, preset};

#[test]
fn every_preset_loads_and_validates_at_both_scales() {
    assert_eq!(PRESETS.len(), 9);
    for p in PRESETS {
        for scale in [Scale::Quick, Scale::Paper] {
            let e = p
                .load(scale)
                .unwrap_or_else(|err| panic!("{} {scale:?}: {err}", p.name));
            assert!(!e.arms.is_empty());
            for arm in &e.arms {
                arm.trainer.validate().expect("validated");
            }
            let text = e.config.to_toml_string().expect("serialises");
            plato_experiments::Experiment::from_toml_str(&text, "roundtrip")
                .unwrap_or_else(|err| panic!("{} {scale:?} round trip: {err}", p.name));
        }
    }
}

#[test]
fn paper_scale_follows_the_paper_protocol() {
    for p in PRESETS {
        let e = p.load(Scale::Paper).expect("loads");
        assert_eq!(e.seeds.len(), 10, "{}", p.name);
        assert_eq!(e.config.evaluation.flights, 20, "{}", p.name);
        assert_eq!(e.config.flight_time_s, 120.0, "{}", p.name);
        assert!(e.iterations() >= 10, "{}", p.name);
        let q = p.load(Scale::Quick).expect("loads");
        assert!(q.job_count() * q.iterations() < e.job_count() * e.iterations());
        assert_ne!(
            q.output, e.output,
            "{}: scales write to different folders",
            p.name
        );
    }
}

#[test]
fn comparison_presets_have_every_schedule_at_paper_scale() {
    for name in [
        "canyon_laser",
        "canyon_camera",
        "switching_camera",
        "forest_laser",
        "forest_camera",
        "forest_laser_commands",
    ] {
        let e = load_preset(name, Scale::Paper).expect("loads");
        let methods: Vec<Method> = e.arms.iter().map(|a| a.method).collect();
        assert!(
            methods.iter().any(|m| matches!(m, Method::Plato { .. })),
            "{name}"
        );
        assert!(methods.contains(&Method::Supervised), "{name}");
        let daggers = methods
            .iter()
            .filter(|m| matches!(m, Method::Dagger { .. }))
            .count();
        let coaching = methods
            .iter()
            .filter(|m| matches!(m, Method::DaggerCoaching { .. }))
            .count();
        assert_eq!((daggers, coaching), (4, 4), "{name}");
    }
}

#[test]
fn special_presets_set_what_they_study() {
    let c = load_preset("forest_laser_commands", Scale::Quick).expect("loads");
    assert!(c.arms.iter().all(|a| a.trainer.commands.is_some()));
    let l = load_preset("lambda_sensitivity", Scale::Paper).expect("loads");
    let lambdas: Vec<f64> = l.arms.iter().map(|a| a.method.lambda()).collect();
    assert!(
        lambdas.len() >= 4 && lambdas.windows(2).all(|w| w[0] < w[1]),
        "{lambdas:?}"
    );
    let f = load_preset("full_state_vs_observation", Scale::Quick).expect("loads");
    assert!(f.arms.iter().any(|a| matches!(
        a.trainer.observation,
        plato_quadrotor::ObservationKind::FullState(_)
    )));
    assert!(f.arms.iter().any(|a| matches!(
        a.trainer.observation,
        plato_quadrotor::ObservationKind::Sensor(_)
    )));
    let g = load_preset("mpc_gps_forest", Scale::Paper).expect("loads");
    assert!(g.arms.iter().any(|a| a.method.is_episodic()));
    let s = load_preset("switching_camera", Scale::Paper).expect("loads");
    // Canyon at 6 m/s for the first half of training, then forest at 2 m/s.
    let t = &s.arms[0].trainer;
    assert!(matches!(t.world, plato_world::WorldConfig::Canyon(_)));
    assert_eq!(t.cost.target_speed_m_s, 6.0);
    let switch = t.switch.expect("switches worlds");
    assert_eq!(switch.at_iteration, 5);
    assert!(matches!(switch.world, plato_world::WorldConfig::Forest(_)));
    assert_eq!(switch.cost.target_speed_m_s, 2.0);
}

#[test]
fn unknown_preset_lists_the_names() {
    let msg = preset("forest_cam").expect_err("unknown").to_string();
    assert!(
        msg.contains("forest_camera") && msg.contains("mpc_gps_forest"),
        "{msg}"
    );
}
