//! Environment throughput: agent-steps per second on `paper-default` with the greedy flight rule
//! acting, one thread: in the learners' environment (U0's queue), and with the auction planner
//! re-planning as suspects arrive. `cargo bench -p kestrel-core --bench env_throughput`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kestrel_core::eval::{Method, run_episode};
use kestrel_core::policy::{GreedyFine, Policy};
use kestrel_core::{EnvOptions, Environment, Preset};

fn paper_default_episode(c: &mut Criterion) {
    let seed = 1000;
    let mut group = c.benchmark_group("env");
    for (name, options) in [
        ("paper_default_greedy_episode", EnvOptions::default()),
        ("paper_default_auction_episode", Method::Auction.options()),
    ] {
        let mut env = Environment::new(Preset::PaperDefault.generate(seed), options).expect("valid preset");
        let mut policy = GreedyFine;
        // One episode's agent-steps, so criterion reports agent-steps per second.
        let steps = run_episode(&mut env, &mut policy, seed).steps;
        group.throughput(Throughput::Elements(u64::from(steps) * env.agents() as u64));
        group.bench_function(name, |b| b.iter(|| run_episode(&mut env, &mut policy as &mut dyn Policy, seed)));
    }
    group.finish();
}

criterion_group!(benches, paper_default_episode);
criterion_main!(benches);
