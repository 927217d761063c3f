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

#[derive(Clone, Debug)]
struct Node {
    min: Vec3,
    size: f32,
    children: [u32; 8],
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
        Node { min, size, children: [NONE; 8], child_reach: [0.0; 8], records: Vec::new(), reach: Vec::new() }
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
                    let off =
                        Vec3::new((octant & 1) as f32, ((octant >> 1) & 1) as f32, ((octant >> 2) & 1) as f32) * half;
                    let new = Node::new(self.nodes[node].min + off, half);
                    self.nodes.push(new);
                    let index = self.nodes.len() - 1;
                    self.nodes[node].children[octant] = index as u32;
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
        for octant in (0..8usize).rev() {
            let c = node.children[octant];
            if c == NONE {
                continue;
            }
            let corner = Vec3::new((octant & 1) as f32, ((octant >> 1) & 1) as f32, ((octant >> 2) & 1) as f32);
            let lo = node.min + corner * half;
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
