//! The port equals PettingZoo/MPE2 simple_spread_v3 step for step on identical actions: every
//! observation and reward to 1e-5 (fixture from `learn/reference/make_simple_spread_fixture.py`).

use kestrel_learn::simple_spread::{ACTION_DIM, SimpleSpread, SpreadConfig};

#[derive(serde::Deserialize)]
struct Step {
    actions: Vec<[f64; ACTION_DIM]>,
    obs: Vec<Vec<f64>>,
    rewards: Vec<f64>,
    truncated: Vec<bool>,
}

#[derive(serde::Deserialize)]
struct Episode {
    agent_pos: Vec<[f64; 2]>,
    landmark_pos: Vec<[f64; 2]>,
    initial_obs: Vec<Vec<f64>>,
    steps: Vec<Step>,
}

#[derive(serde::Deserialize)]
struct Fixture {
    episodes: Vec<Episode>,
}

fn close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (a, b)) in got.iter().zip(want).enumerate() {
        assert!((a - b).abs() <= 1e-5, "{what}[{k}]: {a} vs mpe2 {b}");
    }
}

#[test]
fn every_step_equals_mpe2() {
    let f: Fixture = serde_json::from_str(include_str!("fixtures/simple_spread_v3.json")).expect("fixture");
    let mut rewards = Vec::new();
    let mut obs = Vec::new();
    let mut collisions_seen = false;
    for (e, ep) in f.episodes.iter().enumerate() {
        let mut env = SimpleSpread::from_state(SpreadConfig::default(), ep.agent_pos.clone(), ep.landmark_pos.clone());
        for (i, want) in ep.initial_obs.iter().enumerate() {
            env.observe(i, &mut obs);
            close(&obs, want, &format!("episode {e} reset obs {i}"));
        }
        for (t, s) in ep.steps.iter().enumerate() {
            let truncated = env.step(&s.actions, &mut rewards);
            close(&rewards, &s.rewards, &format!("episode {e} step {t} rewards"));
            collisions_seen |= s.rewards.iter().any(|r| *r != s.rewards[0]);
            for (i, want) in s.obs.iter().enumerate() {
                env.observe(i, &mut obs);
                close(&obs, want, &format!("episode {e} step {t} obs {i}"));
            }
            assert_eq!(truncated, s.truncated[0], "episode {e} step {t} truncation");
        }
    }
    assert!(collisions_seen, "the fixture should exercise the collision term");
}
