//! Criterion bench of the contact law (the linear law on fixed inputs), of the two pair kernels
//! (vectorised and generic) on the settled peer bed's pair list, of one engine step of the peer
//! bed, and of a fused 100-step run of it.
#![allow(missing_docs)]
use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use rodbox_contact::{ContactInput, ContactLawSpec, ContactModel, DampingSpec, History};

fn kernel(c: &mut Criterion) {
    let law =
        ContactLawSpec::default().with_damping(DampingSpec::MassVelocity { gamma_n: 200.0, gamma_t: 100.0 }).build();
    let inputs: Vec<ContactInput> = (0..4096)
        .map(|k| {
            let s = (k as f64 * 0.618).fract();
            ContactInput {
                overlap: 1e-6 * (s - 0.2),
                vn: 0.01 * (s - 0.5),
                vt: 0.02 * (0.5 - s),
                w_rel: 0.0,
                m_eff: 0.038,
                r_eff: 0.0015,
            }
        })
        .collect();
    let mut hist = vec![History::default(); inputs.len()];
    let mut g = c.benchmark_group("contact_kernel");
    g.throughput(Throughput::Elements(inputs.len() as u64));
    g.bench_function("linear_4096", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for (ci, h) in inputs.iter().zip(hist.iter_mut()) {
                let o = law.force(black_box(ci), h, 5e-6);
                acc += o.fnorm + o.ft;
            }
            black_box(acc)
        })
    });
    g.finish();

    // the two pair kernels alone on the settled bed's pair list (20000 steps: 6029 candidate
    // pairs, ~60 % touching); the same bits (fast_kernel_equals_generic_bitwise), checked here
    // once more on this list before timing
    let mut settled = rodbox::bench::bed_world(100, 20).expect("bed");
    settled.run(20_000).expect("settle");
    let mut pk = rodbox_sim::PairKernels::of(&settled);
    let mut pg = rodbox_sim::PairKernels::of(&settled);
    assert!(pk.fast(5e-6), "the bed's law has the fast kernel");
    pg.generic(5e-6);
    assert!(pk.records().iter().zip(pg.records()).all(|(a, b)| a == b), "fast and generic records differ");
    let mut g = c.benchmark_group("pair_kernel");
    g.throughput(Throughput::Elements(pk.len() as u64));
    g.bench_function("fast_bed_settled", |b| b.iter(|| black_box(pk.fast(black_box(5e-6)))));
    g.bench_function("generic_bed_settled", |b| b.iter(|| pg.generic(black_box(5e-6))));
    g.finish();

    let mut world = rodbox::bench::bed_world(100, 20).expect("bed");
    let mut g = c.benchmark_group("engine_step");
    g.throughput(Throughput::Elements(world.len() as u64));
    g.bench_function("bed_2090_step", |b| b.iter(|| world.step().expect("step")));
    g.finish();

    // `run(n)` fuses the end of a step with the start of the next (two parallel regions per
    // step instead of three for `step()`): the throughput is per particle-step
    let mut g = c.benchmark_group("engine_run");
    g.throughput(Throughput::Elements(100 * world.len() as u64));
    g.bench_function("bed_2090_run_100_steps", |b| b.iter(|| world.run(100).expect("run")));
    g.finish();
}

criterion_group!(benches, kernel);
criterion_main!(benches);
