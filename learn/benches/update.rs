//! One MADDPG update of all agents at batch 1024 (critics, actors, target updates), the unit the
//! issue compares with PyTorch: `bench/maddpg_update.sh` runs this and
//! `learn/reference/maddpg_torch.py update` with the same shapes in one go.

use candle_core::{Device, Tensor};

// As in the `kestrel` binary that trains (cli/src/main.rs).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

use criterion::{Criterion, criterion_group, criterion_main};
use kestrel_learn::env::ActionSpec;
use kestrel_learn::maddpg::{Maddpg, MaddpgArgs};
use kestrel_learn::replay::Batch;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn batch(n: usize, od: usize, ad: usize, rng: &mut ChaCha8Rng) -> Batch {
    let b = 1024;
    let zeros = || Tensor::zeros((b, 1), candle_core::DType::F32, &Device::Cpu).unwrap();
    let mut t = |w: usize, lo: f32, hi: f32| {
        Tensor::from_vec((0..b * w).map(|_| rng.random_range(lo..hi)).collect::<Vec<f32>>(), (b, w), &Device::Cpu)
            .unwrap()
    };
    Batch {
        obs: t(n * od, -1.0, 1.0),
        act: t(n * ad, 0.0, 1.0),
        rew: t(n, -1.0, 0.0),
        next_obs: t(n * od, -1.0, 1.0),
        done: zeros(),
        demo: zeros(),
    }
}

fn update(c: &mut Criterion) {
    let od = kestrel_core::observation::FEATURES;
    for (name, n, od, spec) in [
        (format!("paper-default 7x({od} obs, 9 act)"), 7, od, ActionSpec { discrete: vec![3, 3], continuous: 3 }),
        ("simple_spread 3x(18 obs, 5 act)".to_string(), 3, 18, ActionSpec { discrete: vec![5], continuous: 0 }),
    ] {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let args = MaddpgArgs::paper(0);
        let ad = spec.dim();
        let mut learner = Maddpg::new(n, od, spec, args, &mut rng).unwrap();
        let b = batch(n, od, ad, &mut rng);
        c.bench_function(&format!("maddpg update, batch 1024, {name}"), |bench| {
            bench.iter(|| learner.update(&b, &mut rng).unwrap())
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = update
}
criterion_main!(benches);
