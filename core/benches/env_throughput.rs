//! Environment throughput: agent-steps per second on `paper-default`, one thread: in the
//! learners' environment (the decentralised service) with Greedy-Coop offering and taking views,
//! the same on `paper-hard` (the same sites in wind, with blur and occlusion), with the auction
//! re-planning as suspects arrive, and with the planner (its take-off plan included: every
//! iteration is a whole episode from reset).
//! `cargo bench -p kestrel-core --bench env_throughput`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kestrel_core::eval::{Method, run_episode};
use kestrel_core::{EnvOptions, Environment, Preset};

fn paper_default_episode(c: &mut Criterion) {
    let seed = 1000;
    let mut group = c.benchmark_group("env");
    for (name, preset, options, method) in [
        ("paper_default_greedy_coop_episode", Preset::PaperDefault, EnvOptions::default(), Method::GreedyCoop),
        ("paper_hard_greedy_coop_episode", Preset::PaperHard, EnvOptions::default(), Method::GreedyCoop),
        ("paper_default_auction_episode", Preset::PaperDefault, Method::Auction.options(), Method::Auction),
        ("paper_default_planner_episode", Preset::PaperDefault, Method::Planner.options(), Method::Planner),
    ] {
        let mut env = Environment::new(preset.generate(seed), options).expect("valid preset");
        let mut policy = method.policy();
        // One episode's agent-steps, so criterion reports agent-steps per second.
        let steps = run_episode(&mut env, policy.as_mut(), seed).steps;
        group.throughput(Throughput::Elements(u64::from(steps) * env.agents() as u64));
        group.bench_function(name, |b| b.iter(|| run_episode(&mut env, policy.as_mut(), seed)));
    }
    group.finish();
}

criterion_group!(benches, paper_default_episode);
criterion_main!(benches);
