//! Experiment files: parsing, validation, error messages, overrides.

use plato_algos::Method;
use plato_experiments::{Experiment, ExperimentConfig, ExperimentError};
use plato_quadrotor::ObservationKind;

use crate::common::{TWO_METHODS, tiny_toml};

fn load(text: &str) -> Result<Experiment, ExperimentError> {
    Experiment::from_toml_str(text, "test.toml")
}

fn err(text: &str) -> String {
    match load(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn tiny_file_resolves_into_arms_with_overrides() {
    let e = load(&tiny_toml(TWO_METHODS)).expect("valid");
    assert_eq!(e.seeds, vec![3, 4]);
    assert_eq!(e.arms.len(), 2);
    assert_eq!(e.arms[0].label, "plato(lambda=1)");
    assert_eq!(e.arms[0].method, Method::Plato { lambda: 1.0 });
    assert_eq!(e.arms[1].label, "dagger(one_zero)");
    let t = &e.arms[0].trainer;
    assert_eq!(t.iterations, 2);
    assert_eq!(t.flight_time_s, 1.5);
    assert_eq!(t.evaluation.flights, 2);
    assert_eq!(t.training.epochs, 3, "[trainer.training] override");
    assert_eq!(t.teacher.horizon, 8, "[trainer.teacher] override");
    assert_eq!(t.noise.control_rad_s, 5.0);
    match t.observation {
        ObservationKind::Sensor(plato_world::SensorConfig::Laser(l)) => {
            assert_eq!(l.noise_sigma, 0.05)
        }
        other => panic!("unexpected observation {other:?}"),
    }
    assert_eq!(e.output, std::path::Path::new("results/tiny"));
    assert_eq!(e.job_count(), 4);
}

#[test]
fn file_round_trips_through_toml() {
    let c = ExperimentConfig::from_toml_str(&tiny_toml(TWO_METHODS), "t").expect("valid");
    let text = c.to_toml_string().expect("serialises");
    let back = ExperimentConfig::from_toml_str(&text, "back").expect("parses back");
    assert_eq!(c, back);
    assert_eq!(
        c.resolve().expect("ok").config_hash(),
        back.resolve().expect("ok").config_hash()
    );
}

#[test]
fn unknown_top_level_key_is_named() {
    let text = tiny_toml(TWO_METHODS).replace("iterations = 2", "iterations = 2\niteratons = 3");
    let msg = err(&text);
    assert!(msg.contains("iteratons"), "{msg}");
    assert!(msg.contains("test.toml"), "{msg}");
    assert!(msg.contains("line"), "{msg}");
}

#[test]
fn unknown_method_key_is_named_with_the_allowed_ones() {
    let text = tiny_toml("[[methods]]\nkind = \"plato\"\nlamda = 1.0\n");
    let msg = err(&text);
    assert!(msg.contains("lamda"), "{msg}");
    assert!(msg.contains("lambda"), "{msg}");
}

#[test]
fn unknown_trainer_override_key_is_named_with_its_path() {
    let text = tiny_toml(TWO_METHODS).replace("horizon = 8", "horizn = 8");
    let msg = err(&text);
    assert!(msg.contains("trainer.teacher.horizn"), "{msg}");
    assert!(msg.contains("horizon"), "lists the allowed keys: {msg}");
}

#[test]
fn owned_trainer_keys_cannot_be_overridden() {
    let text = tiny_toml(TWO_METHODS).replace("[trainer.training]", "[trainer.training]\n");
    let text = text.replace(
        "epochs = 3",
        "epochs = 3\n\n[trainer.evaluation]\nflights = 9",
    );
    let msg = err(&text);
    assert!(msg.contains("trainer.evaluation.flights"), "{msg}");
    assert!(msg.contains("evaluation.flights"), "{msg}");
}

#[test]
fn wrong_override_type_is_named() {
    let text = tiny_toml(TWO_METHODS).replace("horizon = 8", "horizon = \"long\"");
    let msg = err(&text);
    assert!(msg.contains("trainer.teacher.horizon"), "{msg}");
    assert!(msg.contains("integer"), "{msg}");
}

#[test]
fn missing_required_fields_are_named() {
    for (field, line) in [
        ("iterations", "iterations = 2\n"),
        ("flight_time_s", "flight_time_s = 1.5\n"),
        ("seeds", "seeds = [3, 4]\n"),
        ("world", "world = \"forest\"\n"),
        ("control_rad_s", "control_rad_s = 5.0\n"),
    ] {
        let text = tiny_toml(TWO_METHODS).replace(line, "");
        let msg = err(&text);
        assert!(msg.contains("missing"), "{field}: {msg}");
        assert!(msg.contains(field), "{field}: {msg}");
    }
    let msg = err(&tiny_toml(""));
    assert!(msg.contains("methods"), "{msg}");
}

#[test]
fn missing_method_parameters_are_named_with_their_index() {
    let text = tiny_toml(&format!(
        "{TWO_METHODS}\n[[methods]]\nkind = \"coaching\"\nlambda = 1.0\n"
    ));
    let msg = err(&text);
    assert!(msg.contains("methods[2].schedule"), "{msg}");
    assert!(msg.contains("one_zero"), "lists the schedules: {msg}");
    let text = tiny_toml("[[methods]]\nkind = \"plato\"\n");
    let msg = err(&text);
    assert!(msg.contains("methods[0].lambda"), "{msg}");
    let text = tiny_toml("[[methods]]\nkind = \"supervised\"\nlambda = 2.0\n");
    let msg = err(&text);
    assert!(msg.contains("methods[0].lambda"), "{msg}");
    assert!(msg.contains("supervised"), "{msg}");
}

#[test]
fn out_of_range_values_are_named_with_the_allowed_range() {
    let cases = [
        (
            "lambda = 1.0",
            "lambda = -2.0",
            "methods[0].lambda",
            "[0, 1e9]",
        ),
        (
            "iterations = 2",
            "iterations = 0",
            "iterations",
            "1..=10000",
        ),
        (
            "flight_time_s = 1.5",
            "flight_time_s = -1.0",
            "flight_time_s",
            "(0, 1e6]",
        ),
        (
            "flights = 2",
            "flights = 0",
            "evaluation.flights",
            "1..=10000",
        ),
        (
            "control_rad_s = 5.0",
            "control_rad_s = 1e9",
            "noise.control_rad_s",
            "[0, 1000]",
        ),
        ("sensor = 0.05", "sensor = nan", "noise.sensor", "[0, 100]"),
        ("seeds = [3, 4]", "seeds = [3, 3]", "seeds[1]", "distinct"),
        (
            "seeds = [3, 4]",
            "seeds = { count = 0 }",
            "seeds.count",
            "1..=10000",
        ),
        (
            "horizon = 8",
            "horizon = 0",
            "TeacherConfig::horizon",
            "1..=500",
        ),
    ];
    for (from, to, field, range) in cases {
        let text = tiny_toml(TWO_METHODS).replacen(from, to, 1);
        assert_ne!(text, tiny_toml(TWO_METHODS), "{from} not found");
        let msg = err(&text);
        assert!(msg.contains(field), "{to}: {msg}");
        assert!(msg.contains(range), "{to}: {msg}");
    }
}

#[test]
fn bad_enum_values_list_the_allowed_ones() {
    let msg = err(&tiny_toml(TWO_METHODS).replace("world = \"forest\"", "world = \"jungle\""));
    assert!(msg.contains("jungle") && msg.contains("canyon"), "{msg}");
    let msg =
        err(&tiny_toml(TWO_METHODS).replace("schedule = \"one_zero\"", "schedule = \"half\""));
    assert!(msg.contains("linear_half"), "{msg}");
}

#[test]
fn duplicate_methods_need_labels() {
    let dup = format!("{TWO_METHODS}\n[[methods]]\nkind = \"plato\"\nlambda = 1.0\n");
    let msg = err(&tiny_toml(&dup));
    assert!(msg.contains("methods[2].label"), "{msg}");
    let labelled = format!("{dup}label = \"plato again\"\n");
    let e = load(&tiny_toml(&labelled)).expect("labels make them distinct");
    assert_eq!(e.arms[2].label, "plato again");
}

#[test]
fn seeds_accept_a_count_with_a_base() {
    let text = tiny_toml(TWO_METHODS).replace("seeds = [3, 4]", "seeds = { count = 3, base = 10 }");
    assert_eq!(load(&text).expect("ok").seeds, vec![10, 11, 12]);
    let text = tiny_toml(TWO_METHODS).replace("seeds = [3, 4]", "seeds = { count = 3, bse = 10 }");
    let msg = err(&text);
    assert!(msg.contains("bse"), "{msg}");
}

#[test]
fn full_state_override_changes_only_that_method() {
    let text = tiny_toml(
        "[[methods]]\nkind = \"plato\"\nlambda = 1.0\n\n[[methods]]\nkind = \"plato\"\nlambda = 1.0\nobservation = \"full_state\"\n",
    );
    let e = load(&text).expect("valid");
    assert!(matches!(
        e.arms[0].trainer.observation,
        ObservationKind::Sensor(_)
    ));
    assert!(matches!(
        e.arms[1].trainer.observation,
        ObservationKind::FullState(_)
    ));
    assert_eq!(e.arms[1].label, "plato(lambda=1)[full_state]");
}

#[test]
fn config_hash_ignores_name_and_output_but_not_results_relevant_fields() {
    let base = load(&tiny_toml(TWO_METHODS)).expect("ok");
    let renamed = load(&tiny_toml(TWO_METHODS).replace(
        "name = \"tiny\"",
        "name = \"other\"\noutput = \"elsewhere\"",
    ))
    .expect("ok");
    assert_eq!(base.config_hash(), renamed.config_hash());
    let changed = load(&tiny_toml(TWO_METHODS).replace("epochs = 3", "epochs = 4")).expect("ok");
    assert_ne!(base.config_hash(), changed.config_hash());
    let fewer = base.clone().with_seed_count(1).expect("ok");
    assert_ne!(base.config_hash(), fewer.config_hash());
}

#[test]
fn garbage_input_is_an_error_not_a_panic() {
    for text in [
        "",
        "=",
        "name = 3",
        "[[methods]]\nkind = 5",
        "\u{0}",
        "seeds = \"x\"",
    ] {
        assert!(load(text).is_err(), "{text:?}");
    }
    let msg = err("name = \"\"\n");
    assert!(!msg.is_empty());
}

#[test]
fn the_schema_in_the_crate_docs_is_a_valid_file() {
    let src = include_str!("../src/lib.rs");
    let mut inside = false;
    let mut text = String::new();
    for line in src.lines() {
        let l = line
            .strip_prefix("//!")
            .unwrap_or("")
            .strip_prefix(' ')
            .unwrap_or("");
        if l.starts_with("```toml") {
            inside = true;
        } else if inside && l.starts_with("```") {
            break;
        } else if inside {
            text.push_str(l);
            text.push('\n');
        }
    }
    assert!(text.contains("[[methods]]"), "found the block");
    let e = load(&text).expect("the documented example is valid");
    assert_eq!(e.arms.len(), 3);
    assert_eq!(e.arms[2].label, "gps, full state");
    assert!(matches!(
        e.arms[2].trainer.observation,
        ObservationKind::FullState(_)
    ));
}

#[test]
fn tables_given_as_arrays_are_refused_naming_the_key_and_the_expected_type() {
    // serde's derived structs accept a sequence of their fields in order, so
    // `evaluation = [1, 2]` used to be read as flights = 1, cap = 2 s.
    let eval = "[evaluation]\nflights = 2\nmax_flight_time_s = 1.0\n";
    let text = tiny_toml(TWO_METHODS).replace(eval, "evaluation = [1, 2]\n");
    let msg = err(&text);
    assert!(msg.contains("evaluation"), "{msg}");
    assert!(msg.contains("expected a table"), "{msg}");
    assert!(msg.contains("found an array"), "{msg}");
    assert!(msg.contains("test.toml") && msg.contains("line"), "{msg}");
    let noise = "[noise]\ncontrol_rad_s = 5.0\norientation = 0.01\nlinear_velocity_m_s = 0.05\nangular_velocity_rad_s = 0.05\nsensor = 0.05\n";
    let text = tiny_toml(TWO_METHODS).replace(noise, "").replace(
        "seeds = [3, 4]",
        "seeds = [3, 4]\nnoise = [5.0, 0.01, 0.05, 0.05, 0.05]",
    );
    let msg = err(&text);
    assert!(
        msg.contains("noise") && msg.contains("expected a table"),
        "{msg}"
    );
    let text = tiny_toml("").replace(
        "seeds = [3, 4]",
        "seeds = [3, 4]\nmethods = [[\"plato\", 1.0]]",
    );
    let msg = err(&text);
    assert!(
        msg.contains("methods[0]") && msg.contains("expected a table"),
        "{msg}"
    );
    let text = tiny_toml(TWO_METHODS).replace(
        "sensor = \"laser\"",
        "sensor = \"laser\"\nlocal_map = [7, 1.0, 3.0]",
    );
    let msg = err(&text);
    assert!(
        msg.contains("local_map") && msg.contains("expected a table"),
        "{msg}"
    );
}

#[test]
fn a_100000_deep_line_gives_a_short_error_without_overflowing_the_stack() {
    let depth = 100_000;
    let text = format!("a = {}{}\n", "[".repeat(depth), "]".repeat(depth));
    let msg = ExperimentConfig::from_toml_str(&text, "deep.toml")
        .expect_err("too deep")
        .to_string();
    assert!(msg.len() < 1_000, "{} bytes: {}", msg.len(), &msg[..300]);
    assert!(msg.contains("deep.toml") && msg.contains("line 1"), "{msg}");
    assert!(
        msg.contains("recursion depth"),
        "names what is wrong: {msg}"
    );
    assert!(msg.contains("more characters"), "says it truncated: {msg}");
    // The same inside [trainer] and with tables instead of arrays.
    let text = tiny_toml(TWO_METHODS).replace(
        "epochs = 3",
        &format!("epochs = {}1{}", "{a=".repeat(depth), "}".repeat(depth)),
    );
    let msg = err(&text);
    assert!(msg.len() < 1_000, "{} bytes", msg.len());
}

#[test]
fn methods_are_read_as_plato_algos_methods_dart_included() {
    let text = tiny_toml("[[methods]]\nkind = \"dart\"\nscale = 0.5\n");
    let e = load(&text).expect("valid");
    assert_eq!(e.arms[0].method, Method::Dart { scale: 0.5 });
    assert_eq!(e.arms[0].label, "dart(scale=0.5)");
    let msg = err(&tiny_toml(
        "[[methods]]\nkind = \"plato\"\nlambda = 1.0\nscale = 0.5\n",
    ));
    assert!(
        msg.contains("methods[0].scale") && msg.contains("plato"),
        "{msg}"
    );
    let msg = err(&tiny_toml("[[methods]]\nkind = \"dart\"\nscale = -1.0\n"));
    assert!(
        msg.contains("methods[0].scale") && msg.contains("[0, 1e6]"),
        "{msg}"
    );
    let msg = err(&tiny_toml("[[methods]]\nkind = \"dagger_plus\"\n"));
    assert!(
        msg.contains("methods[0].kind") && msg.contains("dart"),
        "{msg}"
    );
}

#[test]
fn a_method_may_override_its_own_trainer() {
    let text = tiny_toml(
        "[[methods]]\nkind = \"plato\"\nlambda = 10.0\n\n[[methods]]\nkind = \"plato\"\nlambda = 10.0\n\
         label = \"plato(trust=1)\"\n[methods.trainer.teacher.lambda_adaptation]\ncost_rise = 1.0\n\
         signal = \"trust_region\"\n",
    );
    let e = load(&text).expect("valid");
    assert_eq!(e.arms[1].label, "plato(trust=1)");
    let a = &e.arms[1].trainer.teacher.lambda_adaptation;
    assert_eq!(
        (a.cost_rise, a.signal),
        (1.0, plato_algos::RiseSignal::TrustRegion)
    );
    assert!(!e.arms[0].trainer.teacher.lambda_adaptation.enabled());
    // The fields the experiment sets stay its own, in a method too.
    let text = tiny_toml(
        "[[methods]]\nkind = \"plato\"\nlambda = 1.0\n[methods.trainer]\niterations = 9\n",
    );
    let msg = err(&text);
    assert!(
        msg.contains("methods[0].trainer.iterations") && msg.contains("top-level"),
        "{msg}"
    );
    let text = tiny_toml(
        "[[methods]]\nkind = \"plato\"\nlambda = 1.0\n[methods.trainer.teacher]\nhorizn = 9\n",
    );
    let msg = err(&text);
    assert!(msg.contains("methods[0].trainer.teacher.horizn"), "{msg}");
}

#[test]
fn a_method_can_add_the_optional_ceiling_and_its_keys_are_checked() {
    let ceiling = "[[methods]]\nkind = \"plato\"\nlambda = 1.0\n\n\
                   [methods.trainer.cost.ceiling]\nweight = 2e4\nheight_m = 2.5\n";
    let e = load(&tiny_toml(ceiling)).expect("valid");
    let c = e.arms[0].trainer.cost.ceiling.expect("the ceiling is set");
    assert_eq!((c.weight, c.height_m), (2e4, 2.5));
    let msg = err(&tiny_toml(&ceiling.replace("height_m", "heigth_m")));
    assert!(msg.contains("heigth_m"), "{msg}");
    let msg = err(&tiny_toml(&ceiling.replace("2e4", "-1.0")));
    assert!(msg.contains("ceiling.weight"), "{msg}");
}

#[test]
fn the_ceiling_can_be_added_to_the_task_after_a_switch() {
    let ceiling = "[[methods]]\nkind = \"plato\"\nlambda = 1.0\n\n\
                   [methods.trainer.switch.cost.ceiling]\nheight_m = 2.5\n";
    let text = tiny_toml(ceiling).replace("world = \"forest\"", "world = \"switching\"");
    let e = load(&text).expect("valid");
    let t = &e.arms[0].trainer;
    assert_eq!(
        t.cost.ceiling, None,
        "only the task after the switch has it"
    );
    let after = t.switch.expect("a switching run").cost.ceiling;
    assert_eq!(after.map(|c| c.height_m), Some(2.5));
}
