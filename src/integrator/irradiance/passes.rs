//! The two pass kinds beyond plain snapshot passes (see [`crate::cache::order::PassKind`]):
//! the prepass's re-shade after the merge, and the shared-cache benchmark arm.
use super::{CameraHit, Context, PixelSum, Shaded, Stats};
use crate::cache::{Cache, LookupParams, LookupScratch};
use crate::world::SurfaceHit;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::RwLock;

/// Pixels a thread claims at a time in a [`PassKind::Shared`] pass.
const SHARED_BLOCK: usize = 16;

/// The benchmark arm [`PassKind::Shared`] (§4.5, pbrt-v2's reader–writer lock): threads claim
/// pixels of `chunk` in list order and look up in / insert into one locked cache at once.
/// Not deterministic. Returns (index into `samples`, value) per sample, and the stats.
pub(super) fn shared_pass(
    ctx: &Context,
    shared: &RwLock<Cache>,
    params: &LookupParams,
    chunk: &[u32],
    samples: &[CameraHit],
    spp: u32,
    needs_irradiance: &(dyn Fn(&CameraHit) -> Option<SurfaceHit> + Sync),
) -> (Vec<(usize, Shaded)>, Stats) {
    let next = AtomicUsize::new(0);
    let parts: Vec<(Vec<(usize, Shaded)>, Stats)> = rayon::broadcast(|_| {
        let (mut out, mut st, mut scratch) = (Vec::new(), Stats::default(), LookupScratch::default());
        loop {
            let start = next.fetch_add(SHARED_BLOCK, Ordering::Relaxed);
            if start >= chunk.len() {
                break (out, st);
            }
            for (c, &pixel) in chunk.iter().enumerate().skip(start).take(SHARED_BLOCK) {
                for s in 0..spp {
                    let i = c * spp as usize + s as usize;
                    let sh = match needs_irradiance(&samples[i]) {
                        None => Shaded::default(),
                        Some(hit) => {
                            let found = ctx.lookup(&shared.read().unwrap_or_else(|e| e.into_inner()), params, &hit, &mut scratch, &mut st);
                            match found {
                                Some(r) => Shaded::from_lookup(r),
                                None => {
                                    let record = ctx.create(&samples[i], &hit, pixel, s, None, &mut st);
                                    let sh = Shaded::own(&record);
                                    shared.write().unwrap_or_else(|e| e.into_inner()).insert(record);
                                    sh
                                }
                            }
                        }
                    };
                    out.push((i, sh));
                }
            }
        }
    });
    let mut stats = Stats::default();
    let mut all = Vec::new();
    for (out, st) in parts {
        stats.add(&st);
        all.extend(out);
    }
    all.sort_unstable_by_key(|p| p.0);
    (all, stats)
}

/// After a [`PassKind::Reshade`] pass's merge: looks its samples (pixel, hit, value) up again in
/// the merged cache, in parallel, and replaces the values that changed, in sample order (so the
/// sums are the same for any thread count). Returns the number of pixels re-shaded.
pub(super) fn reshade(ctx: &Context, cache: &Cache, params: &LookupParams, revisit: &[(u32, SurfaceHit, Shaded)], sums: &mut [PixelSum], inv_spp: f32, stats: &mut Stats) -> u64 {
    let again: Vec<(Option<Shaded>, Stats)> = revisit
        .par_iter()
        .map_init(LookupScratch::default, |scratch, (_, hit, _)| {
            let mut st = Stats::default();
            (ctx.lookup(cache, params, hit, scratch, &mut st).map(Shaded::from_lookup), st)
        })
        .collect();
    let (mut last, mut count) = (None, 0);
    for ((pixel, hit, old), (new, st)) in revisit.iter().zip(again) {
        stats.add(&st);
        match new {
            Some(new) if new != *old => {
                let sum = &mut sums[*pixel as usize];
                sum.add(hit.reflectance, old, -inv_spp);
                sum.add(hit.reflectance, &new, inv_spp);
                if last != Some(*pixel) {
                    count += 1;
                    last = Some(*pixel);
                }
            }
            _ => {}
        }
    }
    count
}

