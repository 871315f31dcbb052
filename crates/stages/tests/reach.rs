//! Stage 3: the paper's tables as defaults, the reward of eqs. (7)-(10), Algorithm 1's
//! bookkeeping (database D, Re_alpha, labels that are only written down).
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use within_reach_learn::{ActionBounds, Ddpg, Regressor, RegressorConfig};
use within_reach_sim::{ArmOutcome, SimConfig, World};
use within_reach_stages::fixation::{FixationConfig, FixationPolicy};
use within_reach_stages::perception::{AnomalyConfig, AnomalyLocaliser};
use within_reach_stages::reach::{
    Fixator, LabelNow, ReachConfig, ReachEpisode, ReachState, Slide, contact_step, fixation_stream, guarded_step,
    reward, state, train,
};

#[test]
fn defaults_are_the_papers_tables() {
    let c = ReachConfig::default();
    // Table I
    assert_eq!(c.ddpg.gamma, 0.99);
    assert_eq!(c.max_steps, 100);
    assert_eq!(c.ddpg.batch_size, 256);
    assert_eq!(c.ddpg.replay_capacity, 60_000);
    assert_eq!(c.episodes, 40_000);
    // Table II
    assert_eq!((c.n_upd, c.n_d, c.n_start), (200, 20_000, 20_000));
    // Table III
    assert_eq!((c.noise.theta, c.noise.mu), (0.8, 0.0));
    assert_eq!(c.noise.sigma, vec![0.01, 0.01, 0.01, 0.01, 0.04, 0.04, 0.04]);
    // networks (Section II.E) and the reward (eqs. 8-10)
    assert_eq!(c.ddpg.critic_hidden, vec![250, 200]);
    assert_eq!(c.ddpg.actor_hidden, vec![200, 150]);
    assert_eq!(c.re_alpha.sizes, vec![3, 5, 5, 1]);
    assert_eq!(
        (c.touch_reward, c.contact_reward, c.shaping_exponent),
        (1.0, -0.01, 2.0)
    );
    assert!((c.shaping_scale - 1.0 / 30.0).abs() < 1e-9);
    assert_eq!(c.ddpg.obs_dim, 18, "3 camera + 7 arm angles + 8 touch bits");
    let w = World::default_robot(SimConfig::default()).unwrap();
    assert_eq!(within_reach_stages::reach::state_dim_of(&w), 18);
    assert_eq!(
        c.for_body(&w).unwrap(),
        c,
        "the paper's body binds to the config itself"
    );
    // DDPG's own settings, which the paper does not give: Lillicrap et al.'s
    assert_eq!(
        (c.ddpg.actor_adam.lr, c.ddpg.critic_adam.lr, c.ddpg.tau),
        (1e-4, 1e-3, 0.001)
    );
    assert_eq!(c.ddpg.critic_adam.weight_decay, 1e-2);
    assert_eq!(c.ddpg.actor_adam.weight_decay, 0.0);
    assert_eq!(
        ReachConfig::preset(within_reach_stages::config::Preset::Quick)
            .ddpg
            .critic_adam
            .weight_decay,
        0.0
    );
    // the paper preset takes the simulator's refusal as it is; the quick preset creeps to the
    // contact in 2 halvings (EXPERIMENTS.md, "Stage 3: guarded steps")
    assert_eq!(
        ReachConfig::preset(within_reach_stages::config::Preset::Paper).guarded_halvings,
        0
    );
    assert_eq!(
        ReachConfig::preset(within_reach_stages::config::Preset::Quick).guarded_halvings,
        2
    );
    // the quick preset slides along a contact and stays there; the paper and tiny presets do not
    // (EXPERIMENTS.md, "Stage 3: sliding along the contact, tuning seeds 3-5" and "Stage 3:
    // sliding along the contact, the held-out seeds 101-105")
    use within_reach_stages::config::Preset;
    for (p, slide) in [
        (Preset::Paper, Slide::Off),
        (Preset::Quick, Slide::Stay),
        (Preset::Tiny, Slide::Off),
    ] {
        assert_eq!(ReachConfig::preset(p).slide, slide, "{p}");
    }
    // pi_fix beside the training is the quick preset's only (EXPERIMENTS.md, "Stage 3: pi_fix
    // beside the training, the held-out seeds 101-105"); the paper and tiny presets keep the
    // training's stream
    for (p, beside) in [(Preset::Paper, false), (Preset::Quick, true), (Preset::Tiny, false)] {
        assert_eq!(ReachConfig::preset(p).fixation_beside, beside, "{p}");
    }
    let e = ReachConfig {
        guarded_halvings: 21,
        ..ReachConfig::default()
    }
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("guarded_halvings"), "{e}");
    c.validate().expect("the paper's settings are valid");
    for p in within_reach_stages::config::Preset::ALL {
        ReachConfig::preset(p).validate().unwrap_or_else(|e| panic!("{p}: {e}"));
    }
    assert!(
        ReachConfig {
            n_upd: 30,
            n_d: 20,
            ..ReachConfig::default()
        }
        .validate()
        .is_err()
    );
}

#[test]
fn reward_is_touch_plus_contact_plus_shaping() {
    let c = ReachConfig::default();
    let free = ArmOutcome::default();
    let (fix, virt) = ([-0.5, 0.1, 0.2], [-0.5, 0.4, 0.6]);
    // eq. (10): -(1/30) * ||q_fix - q_virt||^2 = -(0.09 + 0.16) / 30
    let (r, done) = reward(&c, &free, &fix, &virt);
    assert!(!done);
    assert!((r + 0.25 / 30.0).abs() < 1e-6, "{r}");
    // eq. (9): a finger on the table costs 0.01 more
    let table = ArmOutcome {
        finger_table: true,
        ..free
    };
    let (r2, _) = reward(&c, &table, &fix, &virt);
    assert!((r2 - (r - 0.01)).abs() < 1e-6, "{r2}");
    // eq. (8): the palm on the object is the success, 1, no shaping
    let touch = ArmOutcome {
        palm_object: true,
        finger_table: true,
        ..free
    };
    assert_eq!(reward(&c, &touch, &fix, &virt), (1.0, true));
    // the exponent is a setting: 1 gives the plain distance
    let lin = ReachConfig {
        shaping_exponent: 1.0,
        ..ReachConfig::default()
    };
    assert!((reward(&lin, &free, &fix, &virt).0 + 0.5 / 30.0).abs() < 1e-6);
    // at the fixation itself there is nothing to pay
    assert_eq!(reward(&c, &free, &fix, &fix), (0.0, false));
    let mut s = Vec::new();
    state(
        &fix,
        &[0.0; 7],
        &within_reach_sim::Touch::from_bools(&[true, false, false, false, false, false, false, true]),
        &mut s,
    );
    assert_eq!(s.len(), 18);
    assert_eq!(&s[..3], &fix);
    assert_eq!((s[10], s[11], s[17]), (1.0, 0.0, 1.0));
}

/// A cheap pi_fix: the perceived-vector actor, untrained, and a coarse background memory.
fn cheap_pi_fix(world: &World, rng: &mut ChaCha8Rng) -> (FixationConfig, AnomalyLocaliser, FixationPolicy) {
    let fcfg = FixationConfig {
        anomaly: AnomalyConfig {
            memory_step: 0.1,
            ..AnomalyConfig::default()
        },
        ..FixationConfig::default()
    }
    .perceived_actor();
    let (localiser, _) = AnomalyLocaliser::train(world, &fcfg.anomaly, rng).unwrap();
    let policy = FixationPolicy::new(Ddpg::new(&fcfg.ddpg, rng).unwrap(), 2, fcfg.actor_input, None).unwrap();
    (fcfg, localiser, policy)
}

/// The tiny preset for `episodes` short episodes (12 steps) from a pose near the table, under a
/// large noise: refusals, refusals after contacts and backward actions on the last step happen.
fn near_table(episodes: usize) -> ReachConfig {
    let mut cfg = ReachConfig::preset(within_reach_stages::config::Preset::Tiny);
    cfg.episodes = episodes;
    cfg.max_steps = 12;
    cfg.q0 = Some(within_reach_sim::bench::REACH_POSE.to_vec());
    cfg.ddpg.replay_capacity = 1000;
    cfg.noise.sigma = vec![0.3; 7];
    cfg.ddpg.action_bounds = ActionBounds::uniform(7, -0.1, 0.1);
    cfg
}

/// Algorithm 1 with `cfg` from a fixed seed, with the cheap pi_fix and an untrained f_eta.
fn train_near_table(world: &World, cfg: &ReachConfig, on_episode: impl FnMut(&ReachEpisode)) -> ReachState {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (fcfg, mut localiser, mut policy) = cheap_pi_fix(world, &mut rng);
    let mut f_eta = Regressor::new(&RegressorConfig::default(), &mut rng).unwrap();
    let mut fixator = Fixator {
        config: &fcfg,
        policy: &mut policy,
        localiser: &mut localiser,
    };
    train(
        world,
        cfg,
        &mut fixator,
        &mut f_eta,
        &mut rng,
        7,
        None,
        None,
        None,
        on_episode,
    )
    .unwrap()
}

/// A refused step is a transition whose s' is where the arm was stopped (Algorithm 1's listing:
/// the backward action comes next, with no transition): one transition per policy step, none for
/// backward actions, one terminal transition worth r_touch per success; the steps refused from a
/// configuration in contact break the chain of s' -> next s (the backward action moves the arm
/// in between), and an episode whose last step is a backward action has no time-out transition.
/// Short episodes from a pose near the table, under a large noise, so that refusals, refusals
/// after contacts and backward actions on the last step all happen.
#[test]
fn a_refused_step_stores_where_the_arm_was_stopped() {
    let world = World::default_robot(SimConfig::default()).unwrap();
    #[derive(Debug, Default)]
    struct Counts {
        refused: usize,
        breaks: usize,
        timeouts: usize,
        failures: usize,
        terminals: usize,
        successes: usize,
    }
    let run = |guarded_halvings: usize| {
        let mut cfg = near_table(30);
        cfg.guarded_halvings = guarded_halvings;
        let (mut c, mut stored) = (Counts::default(), 0);
        let st = train_near_table(&world, &cfg, |m| {
            c.refused += m.backward;
            stored += m.steps - m.backward;
            c.successes += m.success as usize;
            // an object drawn into the arm at q0 blocks the whole episode: no transition at all
            c.failures += (!m.success && m.backward < m.steps) as usize;
        });
        assert_eq!(
            st.replay.len(),
            stored,
            "one transition per policy step, none for backward actions"
        );
        for i in 0..st.replay.len() {
            let (_, _, r, s2, terminal, timeout) = st.replay.get(i);
            c.terminals += terminal as usize;
            c.timeouts += timeout as usize;
            if terminal {
                assert_eq!(r, cfg.touch_reward, "a terminal transition is the touch");
            }
            if !terminal && !timeout && i + 1 < st.replay.len() && s2 != st.replay.get(i + 1).0 {
                c.breaks += 1;
            }
        }
        c
    };
    for guarded in [0, 6] {
        let c = run(guarded);
        assert!(c.refused >= 20, "the scenario refuses steps: {c:?}");
        assert_eq!(c.terminals, c.successes, "one terminal transition per success: {c:?}");
    }
    let c = run(0);
    assert!(
        c.breaks >= 5,
        "blocked: the steps refused from a contact store s' where the policy does not act next: {c:?}"
    );
    // an episode whose last step is a backward action has no time-out transition here
    assert!(c.timeouts < c.failures, "{c:?}");
}

#[test]
fn algorithm_1_fills_d_from_n_start_trains_re_alpha_and_only_writes_labels_down() {
    let world = World::default_robot(SimConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let (fcfg, mut localiser, mut policy) = cheap_pi_fix(&world, &mut rng);
    let mut f_eta = Regressor::new(&RegressorConfig::default(), &mut rng).unwrap();
    let mut cfg = ReachConfig::preset(within_reach_stages::config::Preset::Tiny);
    cfg.episodes = 12;
    cfg.n_start = 4;
    cfg.n_upd = 3;
    cfg.n_d = 5;
    let mut fixator = Fixator {
        config: &fcfg,
        policy: &mut policy,
        localiser: &mut localiser,
    };
    let mut asked = 0;
    let mut label = LabelNow::new(|_: &World| {
        asked += 1;
        asked % 2 == 0
    });
    let mut rows = Vec::new();
    let out = train(
        &world,
        &cfg,
        &mut fixator,
        &mut f_eta,
        &mut rng,
        7,
        Some(&mut label),
        None,
        None,
        |m| rows.push(m.clone()),
    )
    .unwrap();
    drop(label);
    assert_eq!(asked, 12, "one label per episode");
    assert_eq!(rows.len(), 12);
    for (i, m) in rows.iter().enumerate() {
        assert_eq!(m.episode, i);
        assert_eq!(m.reachable, Some((i + 1) % 2 == 0), "the label is written as given");
        // D: pairs from episode N_start on, at most N_D of them
        let expected = if i < cfg.n_start {
            0
        } else {
            (i - cfg.n_start + 1).min(cfg.n_d)
        };
        assert_eq!(m.d_size, expected, "episode {i}");
        // Re_alpha trains once D holds N_upd pairs
        assert_eq!(m.re_alpha_loss.is_finite(), expected >= cfg.n_upd, "episode {i}");
        assert!(m.steps >= 1 && m.steps <= cfg.max_steps);
        assert!((0.0..=1.0).contains(&m.predicted));
        assert!(m.final_gaze_error.is_finite());
    }
    assert_eq!(out.database.len(), cfg.n_d);
    // the database holds the last N_D episodes' pairs, oldest first
    let last: Vec<[f32; 3]> = rows[rows.len() - cfg.n_d..].iter().map(|m| m.q_cam_fix).collect();
    assert_eq!(out.database.iter().map(|d| d.0).collect::<Vec<_>>(), last);
    // the same seed gives the same run, whatever the labels say
    let mut rng2 = ChaCha8Rng::seed_from_u64(4);
    let (_, mut localiser2, mut policy2) = cheap_pi_fix(&world, &mut rng2);
    let mut f_eta2 = Regressor::new(&RegressorConfig::default(), &mut rng2).unwrap();
    let mut fixator2 = Fixator {
        config: &fcfg,
        policy: &mut policy2,
        localiser: &mut localiser2,
    };
    let mut rows2 = Vec::new();
    train(
        &world,
        &cfg,
        &mut fixator2,
        &mut f_eta2,
        &mut rng2,
        7,
        None,
        None,
        None,
        |m| rows2.push(m.clone()),
    )
    .unwrap();
    for (a, b) in rows.iter().zip(&rows2) {
        assert_eq!(b.reachable, None);
        assert_eq!((a.steps, a.success, a.q_cam_fix), (b.steps, b.success, b.q_cam_fix));
        assert_eq!(a.episode_return.to_bits(), b.episode_return.to_bits());
    }
}

/// A guarded step stops the arm at the contact: over seeded random walks near the table with an
/// object, every command the simulator refuses is, with `k` halvings, carried out along its own
/// direction up to a fraction within `2^-k` of where the refusals start (found by a fine line
/// search with the same refusals), never into a penetration, its outcome the touch report of
/// where the arm stopped; accepted commands and `k = 0` are plain steps.
#[test]
fn guarded_steps_stop_at_the_contact_along_the_command() {
    use rand::Rng;
    use within_reach_sim::ObjectSet;
    use within_reach_sim::bench::REACH_POSE;
    let k = 6;
    let mut w = World::default_robot(SimConfig::default()).unwrap();
    let m = w.config().max_arm_delta;
    let lim = w.arm_limits();
    let mut r = ChaCha8Rng::seed_from_u64(21);
    let (mut refused, mut moved, mut checked) = (0, 0, 0);
    for _ in 0..40 {
        w.place_random_object(ObjectSet::Seen, &mut r);
        if w.reset_arm(&REACH_POSE).blocked {
            continue; // an object drawn into the arm
        }
        for _ in 0..60 {
            let before = w.arm_angles();
            let d: [f32; 7] = std::array::from_fn(|_| r.random_range(-0.12f32..0.12));
            let mut plain = w.clone();
            let p = plain.step_arm(&d);
            let mut g0 = w.clone();
            assert_eq!(guarded_step(&mut g0, &d, 0), p);
            assert_eq!(g0.arm_angles(), plain.arm_angles());
            let mut g = w.clone();
            let out = guarded_step(&mut g, &d, k);
            if !p.blocked {
                assert_eq!(out, p, "an accepted command is a plain step");
                assert_eq!(g.arm_angles(), plain.arm_angles());
                w = plain;
                continue;
            }
            refused += 1;
            assert!(out.blocked, "a refused command reports blocked");
            let dc: [f32; 7] = std::array::from_fn(|i| d[i].clamp(-m, m));
            if (0..7).any(|i| !(lim[i][0]..=lim[i][1]).contains(&(before[i] + dc[i]))) {
                continue; // clamped by a joint limit: not a straight segment
            }
            let after = g.arm_angles();
            let i_max = (0..7).max_by(|&a, &b| dc[a].abs().total_cmp(&dc[b].abs())).unwrap();
            let f = (after[i_max] - before[i_max]) / dc[i_max];
            for i in 0..7 {
                assert!(
                    (after[i] - before[i] - f * dc[i]).abs() < 1e-4,
                    "joint {i} left the command's direction"
                );
            }
            assert!((0.0..1.0).contains(&f), "fraction {f}");
            // where it stopped: no penetration, and the outcome is what is felt there
            let mut probe = w.clone();
            let felt = probe.reset_arm(&after);
            assert!(!felt.blocked, "the guarded step ended in a penetration");
            assert_eq!(ArmOutcome { blocked: true, ..felt }, out);
            // the first refused fraction on a 1/512 grid
            let first = (1..=512)
                .map(|j| j as f32 / 512.0)
                .find(|&t| {
                    let mut c = w.clone();
                    c.move_arm_to(&std::array::from_fn::<f32, 7, _>(|i| before[i] + t * dc[i]))
                        .blocked
                })
                .unwrap();
            if f > 0.0 {
                moved += 1;
            }
            if f <= first {
                // a single contact along the segment (the usual case): the creep ends just short of it
                checked += 1;
                assert!(
                    f >= first - 0.5f32.powi(k as i32) - 1.0 / 512.0 - 1e-4,
                    "stopped at {f}, the refusals start at {first}"
                );
            }
        }
    }
    assert!(
        refused >= 20 && moved >= 10 && checked >= 10,
        "refused {refused}, moved {moved}, checked {checked}"
    );
}

/// Sliding along the contact: over seeded random walks near the table with an object, a command
/// the simulator refuses moves the arm, with either sliding mode, at least as far as the guarded
/// step along every joint and never beyond the command (each joint between the guarded step's
/// displacement and the command), never into a penetration, with the touch report of where it
/// ended; `then_backward` and `stay` move the arm alike and differ only in `blocked`; `off` is the
/// guarded step; accepted commands are plain steps; the same world and command give the same
/// result.
#[test]
fn sliding_moves_along_the_contact_never_into_it() {
    use rand::Rng;
    use within_reach_sim::ObjectSet;
    use within_reach_sim::bench::REACH_POSE;
    let k = 2;
    let mut w = World::default_robot(SimConfig::default()).unwrap();
    let m = w.config().max_arm_delta;
    let mut r = ChaCha8Rng::seed_from_u64(22);
    let (mut refused, mut further, mut stuck, mut completed) = (0, 0, 0, 0);
    for _ in 0..40 {
        w.place_random_object(ObjectSet::Seen, &mut r);
        if w.reset_arm(&REACH_POSE).blocked {
            continue; // an object drawn into the arm
        }
        for _ in 0..60 {
            let before = w.arm_angles();
            let d: [f32; 7] = std::array::from_fn(|_| r.random_range(-0.12f32..0.12));
            let mut guarded = w.clone();
            let g = guarded_step(&mut guarded, &d, k);
            let mut off = w.clone();
            assert_eq!(contact_step(&mut off, &d, k, Slide::Off), g, "off is the guarded step");
            assert_eq!(off.arm_angles(), guarded.arm_angles());
            let mut back = w.clone();
            let ob = contact_step(&mut back, &d, k, Slide::ThenBackward);
            let mut stay = w.clone();
            let os = contact_step(&mut stay, &d, k, Slide::Stay);
            let mut again = w.clone();
            assert_eq!(contact_step(&mut again, &d, k, Slide::Stay), os, "deterministic");
            assert_eq!(again.arm_angles(), stay.arm_angles(), "deterministic");
            assert_eq!(back.arm_angles(), stay.arm_angles(), "the two modes move alike");
            assert_eq!(ArmOutcome { blocked: false, ..ob }, ArmOutcome { blocked: false, ..os });
            if !g.blocked {
                let mut plain = w.clone();
                assert_eq!(plain.step_arm(&d), os, "an accepted command is a plain step");
                assert_eq!(stay.arm_angles(), plain.arm_angles());
                w = plain;
                continue;
            }
            refused += 1;
            let (ga, after) = (guarded.arm_angles(), stay.arm_angles());
            for i in 0..7 {
                let (lo, hi) = {
                    let (a, b) = (ga[i] - before[i], d[i].clamp(-m, m));
                    (a.min(b), a.max(b))
                };
                let moved = after[i] - before[i];
                assert!(
                    moved >= lo - 1e-6 && moved <= hi + 1e-6,
                    "joint {i} moved {moved}, outside [{lo}, {hi}] (guarded step to command)"
                );
            }
            if (0..7).any(|i| (after[i] - ga[i]).abs() > 1e-6) {
                further += 1;
            }
            // where it ended: no penetration, and the outcome is what is felt there
            let felt = w.clone().reset_arm(&after);
            assert!(!felt.blocked, "the slide ended in a penetration");
            assert_eq!(
                ArmOutcome {
                    blocked: os.blocked,
                    ..felt
                },
                os
            );
            assert_eq!(
                os.blocked,
                after == before,
                "stay: blocked only when the arm did not move"
            );
            if after == before {
                stuck += 1;
            }
            if !ob.blocked {
                completed += 1;
            }
            // the walk goes on from where the slide ended, mostly in contact
            w = stay;
        }
    }
    assert!(
        refused >= 20 && further >= 10,
        "refused {refused}, slid further than the guarded step {further}, stuck {stuck}, completed {completed}"
    );
}

/// `fixation_beside`: pi_fix on a thread of its own gives each episode the object and the
/// q_cam_fix that pi_fix gives from that episode's own stream alone, whatever the training drew;
/// two runs are the same run, and the in-thread run (the training's stream) fixates others.
#[test]
fn fixations_beside_the_training_come_from_each_episodes_own_stream() {
    let world = World::default_robot(SimConfig::default()).unwrap();
    let mut cfg = near_table(8);
    cfg.fixation_beside = true;
    let rows = |cfg: &ReachConfig| {
        let mut rows = Vec::new();
        train_near_table(&world, cfg, |m| rows.push(m.clone()));
        rows
    };
    let (a, b) = (rows(&cfg), rows(&cfg));
    assert_eq!(a.len(), 8);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.steps, x.success, x.q_cam_fix), (y.steps, y.success, y.q_cam_fix));
        assert_eq!(x.episode_return.to_bits(), y.episode_return.to_bits());
    }
    // what pi_fix does alone, episode by episode, from the streams of train_near_table's seed 7
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (fcfg, mut localiser, mut policy) = cheap_pi_fix(&world, &mut rng);
    let mut fixator = Fixator {
        config: &fcfg,
        policy: &mut policy,
        localiser: &mut localiser,
    };
    let mut task = fcfg.head_task(&world);
    for (e, row) in a.iter().enumerate() {
        let q = fixator.place_and_fixate(&mut task, cfg.object_set, &mut fixation_stream(7, e));
        assert_eq!(row.q_cam_fix, q, "episode {e}");
    }
    let distinct: std::collections::HashSet<_> = a.iter().map(|m| m.q_cam_fix.map(f32::to_bits)).collect();
    assert!(distinct.len() > 4, "the episodes fixate different objects");
    cfg.fixation_beside = false;
    let here = rows(&cfg);
    assert_ne!(
        here.iter().map(|m| m.q_cam_fix).collect::<Vec<_>>(),
        a.iter().map(|m| m.q_cam_fix).collect::<Vec<_>>()
    );
}
