//! The two pass kinds beyond plain snapshot passes (see [`crate::cache::order::PassKind`]):
//! the prepass's re-shade after the merge, and the shared-cache benchmark arm.
use super::{CameraHit, Context, GatherMode, PixelSum, Shaded, Stats};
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
                            let found = ctx.lookup(
                                &shared.read().unwrap_or_else(|e| e.into_inner()),
                                params,
                                &hit,
                                &mut scratch,
                                &mut st,
                            );
                            match found {
                                Some(r) => Shaded::from_lookup(r),
                                None => {
                                    let record = ctx.create(&samples[i], &hit, pixel, s, GatherMode::Serial, &mut st);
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
pub(super) fn reshade(
    ctx: &Context,
    cache: &Cache,
    params: &LookupParams,
    revisit: &[(u32, SurfaceHit, Shaded)],
    sums: &mut [PixelSum],
    inv_spp: f32,
    stats: &mut Stats,
) -> u64 {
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

/// Rounds after which every remaining miss gathers (bounds the work of
/// [`snapshot_rounds`] where records fail to cover their neighbours, e.g. at silhouettes).
const MAX_DEFERRAL_ROUNDS: usize = 4;

/// Runs the lookups of a snapshot pass's chunk in deterministic rounds, so that neighbouring
/// misses of one pass do not each gather a record (§4.4, §4.6).
///
/// Each round: all pending samples look up in parallel in the frozen cache; the misses, in
/// canonical (sample-index) order, are split greedily into *leaders* — at least `spacing` pixels
/// from every earlier leader of the round — and *followers*; leaders gather in parallel and
/// their records are merged in canonical order; followers try again in the next round against
/// the cache with the leaders' records (a leader's validity radius is at least the minimum
/// pixel spacing, so it usually covers them). The outcome depends only on the chunk, never on
/// the thread count. Returns each sample's value and the records it created.
#[allow(clippy::too_many_arguments)]
pub(super) fn snapshot_rounds(
    ctx: &Context,
    cache: &mut Cache,
    params: &LookupParams,
    chunk: &[u32],
    samples: &[CameraHit],
    spp: u32,
    spacing: f32,
    needs_irradiance: &(dyn Fn(&CameraHit) -> Option<SurfaceHit> + Sync),
    stats: &mut Stats,
) -> (Vec<Shaded>, u64) {
    let mut shaded = vec![Shaded::default(); samples.len()];
    let mut todo: Vec<usize> = (0..samples.len()).filter(|&i| needs_irradiance(&samples[i]).is_some()).collect();
    let mut created = 0u64;
    let mut round = 0;
    while !todo.is_empty() {
        let snapshot = &*cache;
        let looked: Vec<(usize, Option<Shaded>, Stats)> = todo
            .par_iter()
            .map_init(LookupScratch::default, |scratch, &i| {
                let mut st = Stats::default();
                let hit = needs_irradiance(&samples[i]).expect("filtered above");
                let found = ctx.lookup(snapshot, params, &hit, scratch, &mut st).map(Shaded::from_lookup);
                (i, found, st)
            })
            .collect();
        let mut misses = Vec::new();
        for (i, found, st) in looked {
            stats.add(&st);
            match found {
                Some(sh) => shaded[i] = sh,
                None => misses.push(i),
            }
        }
        round += 1;
        let (leaders, followers) =
            if round > MAX_DEFERRAL_ROUNDS { (misses, Vec::new()) } else { split_leaders(&misses, samples, spacing) };
        let gather = |i: usize, mode: GatherMode| {
            let mut st = Stats::default();
            let hit = needs_irradiance(&samples[i]).expect("filtered above");
            let (pixel, s) = (chunk[i / spp as usize], (i % spp as usize) as u32);
            (i, ctx.create(&samples[i], &hit, pixel, s, mode, &mut st), st)
        };
        // Many leaders: one gather per thread at a time; few: each gather's strata split over
        // the pool, so a round with a handful of leaders still keeps every thread busy.
        let records: Vec<(usize, crate::cache::Record, Stats)> = if leaders.len() >= 4 * rayon::current_num_threads() {
            leaders.par_iter().map(|&i| gather(i, GatherMode::Serial)).collect()
        } else {
            leaders.iter().map(|&i| gather(i, GatherMode::Rayon)).collect()
        };
        let mut pending = Vec::with_capacity(records.len());
        for (i, record, st) in records {
            stats.add(&st);
            shaded[i] = Shaded::own(&record);
            let (pixel, s) = (chunk[i / spp as usize], i % spp as usize);
            pending.push((pixel as u64 * spp as u64 + s as u64, record));
        }
        created += pending.len() as u64;
        cache.merge(pending);
        todo = followers;
    }
    (shaded, created)
}

/// Splits misses (sample indices in canonical order) into leaders, each at least `spacing`
/// pixels from every earlier leader, and the followers that are not.
fn split_leaders(misses: &[usize], samples: &[CameraHit], spacing: f32) -> (Vec<usize>, Vec<usize>) {
    use std::collections::HashMap;
    let cell = |r: glam::Vec2| ((r.x / spacing).floor() as i64, (r.y / spacing).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<glam::Vec2>> = HashMap::new();
    let (mut leaders, mut followers) = (Vec::new(), Vec::new());
    for &i in misses {
        let r = samples[i].raster;
        let (cx, cy) = cell(r);
        let near = (cx - 1..=cx + 1).any(|x| {
            (cy - 1..=cy + 1).any(|y| grid.get(&(x, y)).is_some_and(|v| v.iter().any(|l| l.distance(r) < spacing)))
        });
        if near {
            followers.push(i);
        } else {
            grid.entry((cx, cy)).or_default().push(r);
            leaders.push(i);
        }
    }
    (leaders, followers)
}
