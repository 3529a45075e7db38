//! Environment throughput: agent-steps per second on `paper-default` with Greedy-Fine acting,
//! one thread. `cargo bench -p kestrel-core --bench env_throughput`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use kestrel_core::eval::run_episode;
use kestrel_core::policy::{GreedyFine, Policy};
use kestrel_core::{EnvOptions, Environment, Preset};

fn paper_default_episode(c: &mut Criterion) {
    let seed = 1000;
    let mut env = Environment::new(Preset::PaperDefault.generate(seed), EnvOptions::default()).expect("valid preset");
    let mut policy = GreedyFine;
    // One episode's agent-steps, so criterion reports agent-steps per second.
    let steps = run_episode(&mut env, &mut policy, seed).steps;
    let agent_steps = u64::from(steps) * env.agents() as u64;
    let mut group = c.benchmark_group("env");
    group.throughput(Throughput::Elements(agent_steps));
    group.bench_function("paper_default_greedy_fine_episode", |b| {
        b.iter(|| run_episode(&mut env, &mut policy as &mut dyn Policy, seed))
    });
    group.finish();
}

criterion_group!(benches, paper_default_episode);
criterion_main!(benches);
