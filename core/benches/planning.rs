//! Planning time on `paper-default` (seed 1000): one re-plan of U0's fine-task service halfway
//! through a mission (step 150), the planner's against the auction's, and the planner's take-off
//! plan (a reset: the survey routes solved by vrp-core and the first surveys laid out) against a
//! reset under the auction. `cargo bench -p kestrel-core --bench planning`.

use criterion::{Criterion, criterion_group, criterion_main};
use kestrel_core::action::Action;
use kestrel_core::eval::Method;
use kestrel_core::{Environment, Preset};

/// The environment of `method` after `steps` steps of seed 1000.
fn halfway(method: Method, steps: u32) -> Environment {
    let seed = 1000;
    let mut env = Environment::new(Preset::PaperDefault.generate(seed), method.options()).expect("valid preset");
    env.reset(seed);
    let mut policy = method.policy();
    let mut actions = vec![Action::default(); env.agents()];
    while !env.done() && env.steps() < steps {
        policy.act(env.observations(), &mut actions);
        env.step(&actions);
    }
    env
}

fn planning(c: &mut Criterion) {
    let mut group = c.benchmark_group("plan");
    for method in [Method::Auction, Method::Planner] {
        let mut env = halfway(method, 150);
        group.bench_function(format!("replan_{}", method.name()), |b| b.iter(|| env.replan_now()));
    }
    for method in [Method::Auction, Method::Planner] {
        let mut env = halfway(method, 0);
        group.bench_function(format!("take_off_{}", method.name()), |b| b.iter(|| env.reset(1000).len()));
    }
    group.finish();
}

criterion_group!(benches, planning);
criterion_main!(benches);
