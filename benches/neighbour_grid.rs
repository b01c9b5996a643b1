//! Criterion bench of the cell-grid neighbour search on the peer bed (2090 disks).
#![allow(missing_docs)]
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rodbox_core::grid::{CellGrid, PairList};

fn grid(c: &mut Criterion) {
    let disks = rodbox_packing::lammps_bed(100, 20, 0.006, 0.00598);
    let x: Vec<f64> = disks.iter().map(|d| d.pos.x).collect();
    let y: Vec<f64> = disks.iter().map(|d| d.pos.y).collect();
    let r: Vec<f64> = disks.iter().map(|d| d.radius).collect();
    let mut g = CellGrid::new();
    let mut out = PairList::default();
    let mut group = c.benchmark_group("neighbour_grid");
    group.throughput(Throughput::Elements(x.len() as u64));
    group.bench_function("bed_2090_build", |b| b.iter(|| g.build(&x, &y, &r, 0.0006, &mut out)));
    group.finish();
}

criterion_group!(benches, grid);
criterion_main!(benches);
