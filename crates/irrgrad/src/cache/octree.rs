//! Single-reference, size-sorted octree of records (Ward/Radiance, §3.4): each record lives in
//! exactly one node — the deepest whose children would be no larger than its influence radius
//! a·R — and a lookup visits a node when the query point lies in the node's cube expanded by the
//! node's size on every side. Traversal order is fixed (children 0..8, records in insertion
//! order); lookups additionally sort contributions by record id.
//! Sections (§) refer to `docs/irradiance-caching.md`.
use glam::{Vec3, Vec4};

const MAX_DEPTH: u32 = 24;
const NONE: u32 = u32::MAX;
/// Widening of the child-cube test, relative to the coordinates' magnitude: a child's cube
/// (corner plus half size, each rounded to f32) can end a few ulps short of the region its
/// records were filed in (up to half an ulp per level), and the per-record f32 distance test
/// can accept a point an ulp beyond the reach. 32 ulps cover both at any depth (§3.4).
const SLACK: f32 = 32.0 * f32::EPSILON;

/// The corner of each octant of a unit cube: bit 0 of the octant is x, bit 1 y, bit 2 z.
const OCTANT_CORNERS: [Vec3; 8] = {
    let mut corners = [Vec3::ZERO; 8];
    let mut octant = 0;
    while octant < 8 {
        corners[octant] = Vec3::new((octant & 1) as f32, ((octant >> 1) & 1) as f32, ((octant >> 2) & 1) as f32);
        octant += 1;
    }
    corners
};

#[derive(Clone, Debug)]
struct Node {
    min: Vec3,
    size: f32,
    children: [u32; 8],
    /// Bit `o` set where child `o` exists: a walk visits only those.
    child_mask: u8,
    /// Per child: the largest influence a·R filed anywhere in its subtree (0 for none). A lookup
    /// enters a child only when it is that close to the child's cube: tighter than the child's
    /// size for the intermediate nodes above small records.
    child_reach: [f32; 8],
    records: Vec<u32>,
    /// Per record of `records`: its position and influence a·R (the hot data of a lookup,
    /// kept beside the ids so that a node's records are scanned in one run of memory).
    reach: Vec<Vec4>,
}

impl Node {
    fn new(min: Vec3, size: f32) -> Node {
        Node {
            min,
            size,
            children: [NONE; 8],
            child_mask: 0,
            child_reach: [0.0; 8],
            records: Vec::new(),
            reach: Vec::new(),
        }
    }
}

/// The spatial index: record ids by position and influence radius.
#[derive(Clone, Debug)]
pub struct Octree {
    nodes: Vec<Node>,
    /// Per record id: its node and its index there.
    slots: Vec<(u32, u32)>,
}

impl Octree {
    /// An empty octree whose root cube contains `bounds` (with a small margin).
    pub fn new(bounds: (Vec3, Vec3)) -> Octree {
        let (lo, hi) = bounds;
        let (min, size) = if lo.is_finite() && hi.is_finite() && hi.cmpge(lo).all() {
            let extent = (hi - lo).max_element();
            let size = extent * 1.02 + 1e-3;
            let center = (lo + hi) * 0.5;
            (center - Vec3::splat(size * 0.5), size)
        } else {
            (Vec3::splat(-0.5), 1.0)
        };
        Octree { nodes: vec![Node::new(min, size)], slots: Vec::new() }
    }

    /// Files record `id` at `position` with influence radius `influence` (= a·R).
    pub fn insert(&mut self, id: u32, position: Vec3, influence: f32) {
        let mut node = 0usize;
        let root = &self.nodes[0];
        let inside = position.cmpge(root.min).all() && position.cmple(root.min + Vec3::splat(root.size)).all();
        if inside {
            for _ in 0..MAX_DEPTH {
                let half = self.nodes[node].size * 0.5;
                // Descend while the child is larger than the influence (NaN: stay here).
                if half.partial_cmp(&influence) != Some(std::cmp::Ordering::Greater) {
                    break;
                }
                let mid = self.nodes[node].min + Vec3::splat(half);
                let octant = (position.x >= mid.x) as usize
                    | ((position.y >= mid.y) as usize) << 1
                    | ((position.z >= mid.z) as usize) << 2;
                let child = self.nodes[node].children[octant];
                let reach = &mut self.nodes[node].child_reach[octant];
                *reach = reach.max(influence);
                node = if child == NONE {
                    let off = OCTANT_CORNERS[octant] * half;
                    let new = Node::new(self.nodes[node].min + off, half);
                    self.nodes.push(new);
                    let index = self.nodes.len() - 1;
                    self.nodes[node].children[octant] = index as u32;
                    self.nodes[node].child_mask |= 1 << octant;
                    index
                } else {
                    child as usize
                };
            }
        }
        let slot = (node as u32, self.nodes[node].records.len() as u32);
        self.nodes[node].records.push(id);
        self.nodes[node].reach.push(position.extend(influence));
        let i = id as usize;
        if self.slots.len() <= i {
            self.slots.resize(i + 1, (NONE, NONE));
        }
        self.slots[i] = slot;
    }

    /// Lowers the influence of record `id` to `influence` (a shrunk radius keeps the record in a
    /// node big enough, so it stays where it is). Unknown ids are ignored.
    pub fn shrink(&mut self, id: u32, influence: f32) {
        if let Some(&(node, index)) = self.slots.get(id as usize) {
            if let Some(k) = self.nodes.get_mut(node as usize).and_then(|n| n.reach.get_mut(index as usize)) {
                k.w = k.w.min(influence);
            }
        }
    }

    /// Calls `f` with every record whose influence, scaled by `scale`, covers `p`
    /// (|p − P_i| < scale·a·R_i; a lookup at a threshold f·a passes `scale` = f, §3.4), in a fixed
    /// order (nodes depth first, children in octant order, records in insertion order).
    #[inline]
    pub fn for_each_reaching(&self, p: Vec3, scale: f32, stack: &mut Vec<u32>, mut f: impl FnMut(u32)) {
        self.for_each_reaching_within(p, scale, 0.0, stack, |id, _| f(id))
    }

    /// Calls `f` with every record whose influence, scaled by `scale`, comes within `margin` of
    /// `p` (|p − P_i| < scale·a·R_i + margin) and its (P_i, a·R_i), in the order of
    /// [`Octree::for_each_reaching`]: the records that may cover some point within `margin` of `p`.
    #[inline]
    pub fn for_each_reaching_within(
        &self,
        p: Vec3,
        scale: f32,
        margin: f32,
        stack: &mut Vec<u32>,
        mut f: impl FnMut(u32, Vec4),
    ) {
        let (scale, margin) = (scale.max(0.0), margin.max(0.0));
        stack.clear();
        stack.push(0);
        while let Some(i) = stack.pop() {
            let node = &self.nodes[i as usize];
            for (&r, k) in node.records.iter().zip(&node.reach) {
                let w = k.w * scale + margin;
                if (p - k.truncate()).length_squared() < w * w {
                    f(r, *k);
                }
            }
            self.push_children(node, p, scale, margin, stack);
        }
    }

    /// Calls `f` with every record whose influence may come within `radius` of `p`.
    pub fn query_ball(&self, p: Vec3, radius: f32, f: impl FnMut(u32)) {
        let mut stack = Vec::new();
        self.visit(p, 1.0, radius.max(0.0), &mut stack, f)
    }

    fn visit(&self, p: Vec3, scale: f32, margin: f32, stack: &mut Vec<u32>, mut f: impl FnMut(u32)) {
        stack.clear();
        stack.push(0);
        while let Some(i) = stack.pop() {
            let node = &self.nodes[i as usize];
            for &r in &node.records {
                f(r);
            }
            self.push_children(node, p, scale, margin, stack);
        }
    }

    /// Pushes the children of `node` whose cube, expanded by `scale`·(the largest influence in
    /// the child's subtree) + `margin` on every side, holds `p`, in reverse so that they pop in
    /// octant order 0..8. A record lies inside its node's cube and reaches no farther than its
    /// influence, so no record that may cover `p` is skipped. A child's cube follows from its
    /// parent's (corner plus its octant times half the size): the test loads no child. The
    /// expansion is widened by [`SLACK`] so that the cube's rounding never drops a record.
    #[inline]
    fn push_children(&self, node: &Node, p: Vec3, scale: f32, margin: f32, stack: &mut Vec<u32>) {
        let half = node.size * 0.5;
        let magnitude = p.abs().max_element();
        // The existing children, highest octant first.
        let mut mask = node.child_mask;
        while mask != 0 {
            let octant = 7 - mask.leading_zeros() as usize;
            mask ^= 1 << octant;
            let c = node.children[octant];
            let lo = node.min + OCTANT_CORNERS[octant] * half;
            let reach = node.child_reach[octant] * scale + margin;
            let grow = Vec3::splat(reach + (reach + magnitude) * SLACK);
            if p.cmpge(lo - grow).all() && p.cmple(lo + Vec3::splat(half) + grow).all() {
                stack.push(c);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::SplitMix;
    use super::*;

    /// Points at up to `reach`·influence from records filed at many positions: (visited with
    /// `scale`, all such points).
    fn visits(scale: f32, reach: f32) -> (usize, usize) {
        let influence = 0.05;
        let (mut seen, mut all) = (0, 0);
        let mut stack = Vec::new();
        for i in 0..200 {
            let mut tree = Octree::new((Vec3::splat(-1.0), Vec3::splat(1.0)));
            let p = Vec3::new((i as f32 * 0.6180339).fract(), (i as f32 * 0.4142136).fract(), 0.0) * 1.6 - 0.8;
            tree.insert(0, p, influence);
            for k in 0..16 {
                let phi = std::f32::consts::TAU * k as f32 / 16.0;
                let q = p + Vec3::new(phi.cos(), phi.sin(), 0.0) * (reach * influence * 0.999);
                let mut found = false;
                tree.for_each_reaching(q, scale, &mut stack, |_| found = true);
                seen += found as usize;
                all += 1;
            }
        }
        (seen, all)
    }

    /// The root cube of `Octree::new(bounds)` (finite, ordered bounds), by the same f32 steps.
    fn root_cube((lo, hi): (Vec3, Vec3)) -> (Vec3, f32) {
        let size = (hi - lo).max_element() * 1.02 + 1e-3;
        ((lo + hi) * 0.5 - Vec3::splat(size * 0.5), size)
    }

    /// A point on the boundary planes of a random node at depth 0..=8 below `root` (each
    /// coordinate its node's min, mid-plane or max, or inside), with the node's f32 arithmetic.
    fn node_boundary_point(rng: &mut SplitMix, (mut min, mut size): (Vec3, f32)) -> Vec3 {
        for _ in 0..rng.below(9) {
            let half = size * 0.5;
            let octant = rng.below(8);
            let corner = Vec3::new((octant & 1) as f32, ((octant >> 1) & 1) as f32, ((octant >> 2) & 1) as f32);
            min += corner * half;
            size = half;
        }
        let half = size * 0.5;
        let mut p = Vec3::ZERO;
        for c in 0..3 {
            p[c] = match rng.below(4) {
                0 => min[c],
                1 => min[c] + half,
                2 => min[c] + size,
                _ => min[c] + size * rng.unit_f32(),
            };
        }
        p
    }

    /// Records as the brute-force reference sees them: per id, position and current influence.
    struct Reference {
        records: Vec<(Vec3, f32)>,
        /// Per id, the influence it was filed with (shrinking leaves the record in its node).
        filed: Vec<f32>,
    }

    impl Reference {
        /// The ids with |p − P_i| < scale·a·R_i + margin, by the octree's f32 test, ascending.
        fn reaching(&self, p: Vec3, scale: f32, margin: f32) -> Vec<u32> {
            let (scale, margin) = (scale.max(0.0), margin.max(0.0));
            let ids = self.records.iter().enumerate().filter(|(_, &(q, w))| {
                let w = w * scale + margin;
                (p - q).length_squared() < w * w
            });
            ids.map(|(i, _)| i as u32).collect()
        }
    }

    /// A random influence: log-uniform over 10⁻⁹…10 (beyond the root's size), with zero,
    /// subnormal, huge and infinite ones mixed in.
    fn influence(rng: &mut SplitMix) -> f32 {
        match rng.below(20) {
            0 => 0.0,
            1 => 1e-40,
            2 => 1e6,
            3 => f32::INFINITY,
            _ => 10f32.powf(rng.range_f32(-9.0, 1.0)),
        }
    }

    /// A random record position: inside the bounds, on their faces, edges and corners, on node
    /// boundaries, or a little outside the root.
    fn position(rng: &mut SplitMix, bounds: (Vec3, Vec3)) -> Vec3 {
        let (lo, hi) = bounds;
        let root = root_cube(bounds);
        match rng.below(8) {
            0 | 1 => Vec3::new(rng.range_f32(lo.x, hi.x), rng.range_f32(lo.y, hi.y), rng.range_f32(lo.z, hi.z)),
            2 | 3 => {
                // On a face, edge or corner of the bounds.
                let mut p = Vec3::new(rng.range_f32(lo.x, hi.x), rng.range_f32(lo.y, hi.y), rng.range_f32(lo.z, hi.z));
                for c in 0..3 {
                    match rng.below(3) {
                        0 => p[c] = lo[c],
                        1 => p[c] = hi[c],
                        _ => {}
                    }
                }
                p
            }
            4 => {
                // On a face, edge or corner of the root cube itself.
                let mut p = node_boundary_point(rng, root);
                for c in 0..3 {
                    if rng.below(2) == 0 {
                        p[c] = if rng.below(2) == 0 { root.0[c] } else { root.0[c] + root.1 };
                    }
                }
                p
            }
            5 => (lo + hi) * 0.5 + rng.direction() * root.1 * rng.range_f32(0.6, 1.5),
            _ => node_boundary_point(rng, root),
        }
    }

    /// A tree of `count` random records (ids filed in a shuffled order) and its reference.
    fn random_tree(rng: &mut SplitMix, bounds: (Vec3, Vec3), count: usize) -> (Octree, Reference) {
        let records: Vec<(Vec3, f32)> = (0..count).map(|_| (position(rng, bounds), influence(rng))).collect();
        let mut order: Vec<usize> = (0..count).collect();
        for i in (1..count).rev() {
            order.swap(i, rng.below(i + 1));
        }
        let mut tree = Octree::new(bounds);
        for &i in &order {
            tree.insert(i as u32, records[i].0, records[i].1);
        }
        let filed = records.iter().map(|r| r.1).collect();
        (tree, Reference { records, filed })
    }

    /// Query points: uniform over (a little beyond) the root, node-boundary points, the bounds'
    /// corners, record positions, and points just inside, on and just outside a record's
    /// (scaled) sphere, along the axes and along random directions.
    fn query_point(rng: &mut SplitMix, bounds: (Vec3, Vec3), reference: &Reference, scale: f32, margin: f32) -> Vec3 {
        let root = root_cube(bounds);
        match rng.below(6) {
            0 => {
                root.0 + Vec3::new(rng.unit_f32(), rng.unit_f32(), rng.unit_f32()) * (root.1 * 1.2)
                    - Vec3::splat(root.1 * 0.1)
            }
            1 => node_boundary_point(rng, root),
            2 => {
                let (lo, hi) = bounds;
                Vec3::new(rng.pick(&[lo.x, hi.x]), rng.pick(&[lo.y, hi.y]), rng.pick(&[lo.z, hi.z]))
            }
            _ => {
                let (q, w) = reference.records[rng.below(reference.records.len())];
                let reach = w * scale.max(0.0) + margin.max(0.0);
                let factor = rng.pick(&[0.0, 0.5, 0.999, 1.0 - 1e-6, 1.0, 1.0 + 1e-6, 1.001]);
                let p = q + rng.direction() * (reach * factor);
                if p.is_finite() {
                    p
                } else {
                    q
                }
            }
        }
    }

    /// What `for_each_reaching_within` reports at `p`: ids in call order, with their payloads.
    fn reported(tree: &Octree, p: Vec3, scale: f32, margin: f32) -> Vec<(u32, Vec4)> {
        let mut out = Vec::new();
        let mut stack = Vec::new();
        tree.for_each_reaching_within(p, scale, margin, &mut stack, |id, k| out.push((id, k)));
        out
    }

    /// Checks both reaching queries at `points` × the (scale, margin) pairs against the brute
    /// force: the same ids, none twice, payloads the record's (P_i, current a·R_i).
    fn check_reaching(rng: &mut SplitMix, tree: &Octree, reference: &Reference, bounds: (Vec3, Vec3), points: usize) {
        let mut stack = Vec::new();
        let (mut nonempty, mut total) = (0usize, 0usize);
        for &(scale, margin) in &[(1.0f32, 0.0f32), (1.5, 0.0), (0.5, 0.0), (0.0, 0.0), (1.0, 0.05), (-1.0, 0.01)] {
            for _ in 0..points {
                let p = query_point(rng, bounds, reference, scale, margin);
                let got = reported(tree, p, scale, margin);
                let mut ids: Vec<u32> = got.iter().map(|g| g.0).collect();
                ids.sort_unstable();
                let unique = {
                    let mut u = ids.clone();
                    u.dedup();
                    u
                };
                assert_eq!(ids.len(), unique.len(), "an id reported twice at {p} (scale {scale}, margin {margin})");
                let expected = reference.reaching(p, scale, margin);
                assert_eq!(ids, expected, "at {p}, scale {scale}, margin {margin}");
                for &(id, k) in &got {
                    let (q, w) = reference.records[id as usize];
                    assert_eq!((k.truncate(), k.w), (q, w), "payload of record {id}");
                }
                if margin == 0.0 {
                    let mut plain = Vec::new();
                    tree.for_each_reaching(p, scale, &mut stack, |id| plain.push(id));
                    let order: Vec<u32> = got.iter().map(|g| g.0).collect();
                    assert_eq!(plain, order, "for_each_reaching differs from the margin-0 query at {p}");
                }
                nonempty += !expected.is_empty() as usize;
                total += 1;
            }
        }
        // The points must actually exercise hits as well as misses.
        assert!(nonempty > total / 4 && nonempty < total, "{nonempty} of {total} queries found records");
    }

    /// `for_each_reaching` and `for_each_reaching_within` report exactly the records whose
    /// (scaled, widened) influence sphere holds the query point, each once, whatever the
    /// records' positions (faces, corners, node boundaries, outside the root) and influences
    /// (zero to infinite).
    #[test]
    fn reaching_queries_match_brute_force() {
        let mut rng = SplitMix(0x5eed_0c7e);
        for bounds in [
            (Vec3::new(-1.0, -2.0, -0.5), Vec3::new(3.0, 1.0, 0.5)),
            (Vec3::splat(0.0), Vec3::splat(1.0)),
            (Vec3::new(100.0, 100.0, 100.0), Vec3::new(100.5, 100.25, 101.0)),
        ] {
            let (tree, reference) = random_tree(&mut rng, bounds, 400);
            check_reaching(&mut rng, &tree, &reference, bounds, 400);
        }
    }

    /// After `shrink`, the queries report exactly the records whose shrunk sphere holds the
    /// point; a larger influence does not grow a record and an unknown id changes nothing.
    #[test]
    fn reaching_queries_match_brute_force_after_shrinking() {
        let mut rng = SplitMix(0x5eed_5a11);
        let bounds = (Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 2.0, 1.0));
        let (mut tree, mut reference) = random_tree(&mut rng, bounds, 400);
        for id in 0..reference.records.len() {
            let w = reference.records[id].1;
            let new = match rng.below(4) {
                0 => continue,
                1 => 0.0,
                2 => w * 2.0 + 1.0, // not a shrink: ignored
                _ => w * rng.unit_f32(),
            };
            tree.shrink(id as u32, new);
            reference.records[id].1 = w.min(new);
        }
        tree.shrink(reference.records.len() as u32 + 7, 0.0);
        tree.shrink(u32::MAX, 0.0);
        check_reaching(&mut rng, &tree, &reference, bounds, 400);
    }

    /// `query_ball` reports every record whose influence comes within the radius (|p − P_i| <
    /// a·R_i + radius), each once, and culls by the tree: a record below the root is reported
    /// only within √3·(2s + radius) of its node of size s ≤ max(2·a·R_i, the deepest size).
    #[test]
    fn ball_queries_hold_every_record_within_reach_and_only_nearby_ones() {
        let mut rng = SplitMix(0x5eed_ba11);
        let bounds = (Vec3::new(-2.0, -1.0, 0.0), Vec3::new(2.0, 1.0, 0.5));
        let (root_min, root_size) = root_cube(bounds);
        let (mut tree, mut reference) = random_tree(&mut rng, bounds, 500);
        let deepest = root_size / (1u32 << MAX_DEPTH) as f32;
        let inside = |q: Vec3| q.cmpge(root_min).all() && q.cmple(root_min + Vec3::splat(root_size)).all();
        // Records filed below the root (the root's own are reported by every query).
        let below_root: Vec<bool> =
            reference.records.iter().zip(&reference.filed).map(|(r, &w)| w < root_size * 0.5 && inside(r.0)).collect();
        let below_count = below_root.iter().filter(|&&b| b).count();
        let (mut below_reported, mut within_total, mut queries) = (0usize, 0usize, 0usize);
        for round in 0..2 {
            if round == 1 {
                // Shrinking must not lose a record either (it stays in its node).
                for id in 0..reference.records.len() {
                    let w = reference.records[id].1 * rng.unit_f32();
                    tree.shrink(id as u32, w);
                    reference.records[id].1 = w;
                }
            }
            for _ in 0..1500 {
                let radius = rng.pick(&[0.0, 1e-4, 0.01, 0.1, 0.5]);
                let p = query_point(&mut rng, bounds, &reference, 1.0, radius);
                let mut ids = Vec::new();
                tree.query_ball(p, radius, |id| ids.push(id));
                ids.sort_unstable();
                let n = ids.len();
                ids.dedup();
                assert_eq!(ids.len(), n, "an id reported twice at {p}");
                let within = reference.reaching(p, 1.0, radius);
                for id in &within {
                    assert!(ids.binary_search(id).is_ok(), "record {id} within reach of {p} (radius {radius}) missed");
                }
                for &id in ids.iter().filter(|&&id| below_root[id as usize]) {
                    below_reported += 1;
                    if !inside(p) {
                        continue;
                    }
                    // Node size s ≤ 2·a·R (or the deepest size); p within s + reach + radius
                    // (plus the slack) of the node, whose cube holds the record.
                    let (q, w) = (reference.records[id as usize].0, reference.filed[id as usize]);
                    let s = (2.0 * w).max(deepest);
                    let slack = SLACK * (2.0 * s + radius + p.abs().max_element());
                    let bound = 3f32.sqrt() * (2.0 * s + radius + slack) * 1.001;
                    let d = (p - q).length();
                    assert!(d <= bound, "record {id} ({q}, filed a·R {w}) reported at {p}: {d} > {bound}");
                }
                within_total += within.len();
                queries += 1;
            }
        }
        // Culling must do something: few of the records below the root come up per query.
        let share = below_reported as f64 / (below_count * queries) as f64;
        println!("{below_count} records below the root, {share:.4} of them reported per query");
        assert!(share < 0.1 && within_total > 0, "share {share}");
    }

    /// A record outside the root cube is filed in the root (§3.4): every ball query reports it,
    /// and reaching queries find it exactly within its influence, beside records inside.
    #[test]
    fn a_record_outside_the_bounds_stays_in_the_root_and_is_found() {
        let bounds = (Vec3::splat(-1.0), Vec3::splat(1.0));
        let mut tree = Octree::new(bounds);
        let outside =
            [(Vec3::new(10.0, 0.0, 0.0), 0.5), (Vec3::new(-3.0, -3.0, -3.0), 1e-3), (Vec3::new(0.0, 1.5, 0.0), 0.01)];
        let inside = [(Vec3::new(0.5, 0.5, 0.5), 0.01), (Vec3::new(-0.9, 0.2, 0.0), 0.002)];
        let mut reference = Reference { records: Vec::new(), filed: Vec::new() };
        for (i, &(q, w)) in outside.iter().chain(&inside).enumerate() {
            tree.insert(i as u32, q, w);
            reference.records.push((q, w));
            reference.filed.push(w);
        }
        // The root is always visited and reports all its records: far from everything, a ball
        // query still sees the outside records (so they were filed there), and not the inner ones.
        for p in [Vec3::ZERO, Vec3::new(0.99, -0.99, 0.99), Vec3::splat(50.0)] {
            let mut ids = Vec::new();
            tree.query_ball(p, 0.0, |id| ids.push(id));
            ids.sort_unstable();
            assert_eq!(ids, vec![0, 1, 2], "ball query at {p}");
        }
        let mut rng = SplitMix(0x5eed_0075);
        for _ in 0..2000 {
            let (q, w) = reference.records[rng.below(reference.records.len())];
            let p = q + rng.direction() * w * rng.pick(&[0.0, 0.5, 0.999, 1.0, 1.001, 3.0]);
            let mut ids: Vec<u32> = reported(&tree, p, 1.0, 0.0).iter().map(|g| g.0).collect();
            ids.sort_unstable();
            assert_eq!(ids, reference.reaching(p, 1.0, 0.0), "at {p}");
        }
    }

    /// Bounds that are not a box (an empty scene's inverted or non-finite bounds) give a default
    /// root, and the tree still finds every record, inside it or not; a NaN influence or
    /// position is never reported.
    #[test]
    fn degenerate_bounds_and_nan_records_are_handled() {
        let mut rng = SplitMix(0x5eed_dead);
        for bounds in [
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            (Vec3::splat(f32::NAN), Vec3::ONE),
            (Vec3::ONE, Vec3::ZERO),
        ] {
            let mut tree = Octree::new(bounds);
            let mut reference = Reference { records: Vec::new(), filed: Vec::new() };
            for i in 0..200u32 {
                let q = Vec3::new(rng.range_f32(-2.0, 2.0), rng.range_f32(-2.0, 2.0), rng.range_f32(-2.0, 2.0));
                let w = 10f32.powf(rng.range_f32(-4.0, 0.5));
                tree.insert(i, q, w);
                reference.records.push((q, w));
                reference.filed.push(w);
            }
            tree.insert(200, Vec3::ZERO, f32::NAN);
            tree.insert(201, Vec3::NAN, 1.0);
            for _ in 0..2000 {
                let (q, w) = reference.records[rng.below(reference.records.len())];
                let p = q + rng.direction() * w * rng.pick(&[0.0, 0.999, 1.0, 1.001]);
                let mut ids: Vec<u32> = reported(&tree, p, 1.0, 0.0).iter().map(|g| g.0).collect();
                ids.sort_unstable();
                assert_eq!(ids, reference.reaching(p, 1.0, 0.0), "at {p}");
            }
        }
    }

    /// The float next to `x` towards +∞ (`up`) or −∞ (finite, non-zero `x`).
    fn next_float(x: f32, up: bool) -> f32 {
        let bits = x.to_bits();
        f32::from_bits(if (x > 0.0) == up { bits + 1 } else { bits - 1 })
    }

    /// A record is found out to the last point its sphere covers, even on a face where a
    /// child's cube (corner plus half size, each rounded) ends an ulp short of the region the
    /// record was filed in; and a lookup at a record's own position finds it even when its
    /// influence is below the coordinates' ulp (filed at the deepest level).
    #[test]
    fn records_on_rounded_node_faces_are_found_up_to_their_reach() {
        // With these bounds the first child's upper faces end one ulp below the root's.
        let bounds = (Vec3::new(100.0, 100.0, 100.0), Vec3::new(100.5, 100.25, 101.0));
        let root = &Octree::new(bounds).nodes[0];
        let corner = root.min + Vec3::splat(root.size);
        let half = root.size * 0.5;
        assert!(((root.min + Vec3::splat(half)) + Vec3::splat(half)).cmplt(corner).all(), "no rounded face");
        let mut stack = Vec::new();
        let mut found = |tree: &Octree, p: Vec3| {
            let mut ids = Vec::new();
            tree.for_each_reaching(p, 1.0, &mut stack, |id| ids.push(id));
            ids == [0]
        };
        for influence in [0.1f32, 0.01, 1e-3, 1e-4, 1e-7] {
            let mut tree = Octree::new(bounds);
            tree.insert(0, corner, influence);
            assert!(found(&tree, corner), "record of influence {influence} missed at its own position");
            for axis in 0..3 {
                for up in [true, false] {
                    // The farthest float along the axis that the record's f32 test accepts.
                    let mut p = corner;
                    p[axis] += if up { 0.99 * influence } else { -0.99 * influence };
                    loop {
                        let mut next = p;
                        next[axis] = next_float(p[axis], up);
                        if (next - corner).length_squared() >= influence * influence {
                            break;
                        }
                        p = next;
                    }
                    assert!(found(&tree, p), "influence {influence}: {p} (axis {axis}, up {up}) within reach, missed");
                }
            }
        }
    }

    #[test]
    fn a_scaled_query_visits_every_node_the_scaled_influence_reaches() {
        let (seen, all) = visits(1.5, 1.5);
        assert_eq!(seen, all);
        let (seen, all) = visits(1.0, 1.0);
        assert_eq!(seen, all);
        // Unscaled, the octree alone misses some points of the larger reach (so the test can fail).
        let (seen, all) = visits(1.0, 1.5);
        assert!(seen < all, "{seen} of {all}");
    }
}
