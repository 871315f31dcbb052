//! Configs: paper defaults (Tables I-III, Section II), unknown fields refused, validate names
//! the bad field.

use within_reach_learn::burn_nets::ConvEncoderConfig;
use within_reach_learn::{Activation, ClassifierConfig, DdpgConfig, NoiseConfig, RegressorConfig};

#[test]
fn defaults_hold_the_paper_values() {
    let c = DdpgConfig::default();
    assert_eq!(c.gamma, 0.99); // Table I
    assert_eq!(c.batch_size, 256); // Table I, N_b
    assert_eq!(c.replay_capacity, 60_000); // Table I, N_trans
    assert_eq!((c.obs_dim, c.action_dim), (18, 7)); // Section II.C: 3 + 7 + 8 -> delta q_robot
    assert_eq!(c.actor_mlp().sizes, vec![18, 200, 150, 7]);
    assert_eq!(c.critic_mlp().sizes, vec![25, 250, 200, 1]);
    assert_eq!(c.actor_mlp().output, Activation::Identity); // inverting gradients bound it
    assert_eq!((c.tau, c.actor_adam.lr, c.critic_adam.lr), (0.001, 1e-4, 1e-3)); // this implementation's choices
    c.validate().unwrap();
    let n = NoiseConfig::default(); // Table III
    assert_eq!((n.theta, n.mu), (0.8, 0.0));
    assert_eq!(n.sigma, vec![0.01, 0.01, 0.01, 0.01, 0.04, 0.04, 0.04]);
    assert_eq!(RegressorConfig::default().sizes, vec![7, 10, 5, 3]);
    assert_eq!(ClassifierConfig::default().sizes, vec![3, 5, 5, 1]);
}

#[test]
fn json_round_trip_defaults_and_unknown_fields() {
    let c = DdpgConfig::default();
    let s = serde_json::to_string(&c).unwrap();
    assert_eq!(serde_json::from_str::<DdpgConfig>(&s).unwrap(), c);
    // Missing fields take their defaults.
    let partial: DdpgConfig = serde_json::from_str(r#"{"tau": 0.005}"#).unwrap();
    assert_eq!(
        partial,
        DdpgConfig {
            tau: 0.005,
            ..DdpgConfig::default()
        }
    );
    // Unknown fields are refused (a typo must not be silently ignored).
    let err = serde_json::from_str::<DdpgConfig>(r#"{"tua": 0.005}"#).unwrap_err();
    assert!(err.to_string().contains("tua"), "{err}");
    let with_encoder: DdpgConfig = serde_json::from_str(r#"{"obs_dim": 8192, "encoder": {"features": 64}}"#).unwrap();
    assert_eq!(with_encoder.encoder.as_ref().unwrap().features, 64);
    with_encoder.validate().unwrap();
}

#[test]
fn validate_names_the_bad_field() {
    let cases: Vec<(DdpgConfig, &str)> = vec![
        (
            DdpgConfig {
                tau: 0.0,
                ..DdpgConfig::default()
            },
            "ddpg.tau",
        ),
        (
            DdpgConfig {
                gamma: 1.5,
                ..DdpgConfig::default()
            },
            "ddpg.gamma",
        ),
        (
            DdpgConfig {
                batch_size: 0,
                ..DdpgConfig::default()
            },
            "ddpg.batch_size",
        ),
        (
            DdpgConfig {
                actor_hidden: vec![200, 0],
                ..DdpgConfig::default()
            },
            "ddpg.actor_hidden[1]",
        ),
        (
            DdpgConfig {
                action_dim: 6,
                ..DdpgConfig::default()
            },
            "ddpg.action_bounds",
        ),
        (
            DdpgConfig {
                critic_adam: within_reach_learn::AdamConfig::with_lr(-1.0),
                ..DdpgConfig::default()
            },
            "ddpg.critic_adam.lr",
        ),
        (
            DdpgConfig {
                encoder: Some(ConvEncoderConfig::default()),
                ..DdpgConfig::default()
            },
            "ddpg.obs_dim",
        ),
        (
            DdpgConfig {
                obs_dim: 2 * 8 * 8,
                encoder: Some(ConvEncoderConfig {
                    height: 8,
                    width: 8,
                    ..ConvEncoderConfig::default()
                }),
                ..DdpgConfig::default()
            },
            "ddpg.encoder.kernels",
        ),
    ];
    for (c, field) in cases {
        let err = c.validate().expect_err(field).to_string();
        assert!(err.contains(&format!("`{field}`")), "expected `{field}` in: {err}");
    }
    let bad = DdpgConfig {
        action_bounds: within_reach_learn::ActionBounds {
            min: vec![0.0; 7],
            max: vec![0.0; 7],
        },
        ..DdpgConfig::default()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("ddpg.action_bounds[0]")
    );
}
