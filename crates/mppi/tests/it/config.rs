//! Configs: the paper's defaults, TOML, validation.

use subdiff_mppi::{GoalSetConfig, Mppi, MppiConfig, MppiError};

#[test]
fn the_defaults_are_the_papers() {
    let c = MppiConfig::default();
    assert_eq!((c.num_samples, c.horizon, c.temperature), (80, 10, 0.02));
    assert_eq!(
        (c.first_iterations, c.iterations, c.u_per_command),
        (5, 2, 1)
    );
    assert_eq!(c.noise_sigma, [0.001; 3]);
    let g = GoalSetConfig::default();
    assert_eq!(
        (
            g.remote_weight,
            g.discount,
            g.collision_weight,
            g.smoothness_weight
        ),
        (0.02, 0.6, 10.0, 0.001)
    );
}

#[test]
fn configs_round_trip_through_toml_and_fill_defaults() {
    let c = MppiConfig {
        num_samples: 32,
        seed: 9,
        ..MppiConfig::default()
    };
    let back: MppiConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
    let partial: MppiConfig = toml::from_str("horizon = 20\ntemperature = 0.1\n").unwrap();
    assert_eq!(
        (partial.horizon, partial.temperature, partial.num_samples),
        (20, 0.1, 80)
    );
    assert!(toml::from_str::<MppiConfig>("horizn = 20\n").is_err());
}

#[test]
fn invalid_configs_are_refused_with_the_field() {
    let bad = [
        (
            MppiConfig {
                temperature: 0.0,
                ..MppiConfig::default()
            },
            "temperature",
        ),
        (
            MppiConfig {
                u_min: vec![0.0; 2],
                ..MppiConfig::default()
            },
            "u_min",
        ),
        (
            MppiConfig {
                noise_sigma: vec![],
                ..MppiConfig::default()
            },
            "noise_sigma",
        ),
        (
            MppiConfig {
                u_per_command: 11,
                ..MppiConfig::default()
            },
            "u_per_command",
        ),
        (
            MppiConfig {
                u_init: vec![0.5; 3],
                ..MppiConfig::default()
            },
            "u_init",
        ),
        (
            MppiConfig {
                horizon: 0,
                ..MppiConfig::default()
            },
            "horizon",
        ),
    ];
    for (config, field) in bad {
        match Mppi::new(config) {
            Err(MppiError::Config(message)) => assert!(message.contains(field), "{message}"),
            Err(other) => panic!("{field}: {other}"),
            Ok(_) => panic!("{field}: accepted"),
        }
    }
}
