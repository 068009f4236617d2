//! Saccadic search on a retinotopic sampling grid (paper, sec. 2.2; Smeraldi,
//! Carmona & Bigün 2000).
//!
//! The grid is dense near its centre and sparse in the periphery (log-polar
//! rings), so one placement both refines the current estimate and looks far away.
//! The search centres the grid on the previous position, scores every grid point
//! not scored before, jumps to the best point, and stops when the centre stays
//! (or after `max_steps` placements). Large motions are followed by a few long
//! saccades; small ones converge in 1–2 steps.
//!
//! The search knows nothing about jets: it takes a scoring closure (e.g. the jet
//! similarity of eq. 5 at a position), so this module has no dependency on the
//! Gabor code.

use std::f32::consts::PI;

/// Shape of a [`RetinotopicGrid`]: rings of radius `r_k = r0·ratio^k` for all
/// `r_k ≤ r_max`, `points_per_ring` points on each, odd rings turned by half a
/// step, plus the centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridParams {
    /// Radius of the innermost ring, pixels (the finest step of the search).
    pub r0: f32,
    /// Ratio of successive ring radii (> 1).
    pub ratio: f32,
    /// Largest ring radius, pixels (the longest single saccade).
    pub r_max: f32,
    /// Points on each ring (≥ 3).
    pub points_per_ring: usize,
}

impl Default for GridParams {
    /// For faces ~100–150 px between the outer eye corners at video rates: a
    /// feature point moves up to ~10–15 px between frames on a quick head turn, so
    /// one saccade reaches 16 px and the inner ring gives a 1 px step. Rings at
    /// 1, 1.5, 2.25, 3.4, 5.1, 7.6, 11.4 px, 8 points each: 57 points.
    fn default() -> Self {
        GridParams {
            r0: 1.0,
            ratio: 1.5,
            r_max: 16.0,
            points_per_ring: 8,
        }
    }
}

impl GridParams {
    /// The same grid for a face `factor` times as large (radii scale, the ring
    /// count stays): e.g. `factor = eye_corner_distance / 125.0`.
    pub fn scaled(&self, factor: f32) -> GridParams {
        GridParams {
            r0: self.r0 * factor,
            r_max: self.r_max * factor,
            ..*self
        }
    }
}

/// The offsets of the sampling points from the grid centre (Fig. 4 of the paper).
#[derive(Clone, Debug, PartialEq)]
pub struct RetinotopicGrid {
    params: GridParams,
    offsets: Vec<[f32; 2]>,
}

impl RetinotopicGrid {
    /// Builds the grid. Invalid parameters are repaired rather than rejected, so a
    /// grid always exists: `ratio` below 1.05 becomes 1.05, fewer than 3 points per
    /// ring become 3, and a non-positive `r0` gives the centre alone.
    pub fn new(params: &GridParams) -> RetinotopicGrid {
        let ratio = if params.ratio.is_finite() {
            params.ratio.max(1.05)
        } else {
            1.5
        };
        let n = params.points_per_ring.max(3);
        let mut offsets = vec![[0.0, 0.0]];
        let mut r = params.r0;
        let mut k = 0usize;
        // Guard the loop against absurd inputs (r_max / r0 huge): 64 rings is plenty.
        while r > 0.0 && r.is_finite() && r <= params.r_max * (1.0 + 1e-6) && k < 64 {
            // Alternate rings are turned by half a step so that the points of
            // neighbouring rings interleave, covering directions evenly.
            let phase = if k % 2 == 1 { PI / n as f32 } else { 0.0 };
            for j in 0..n {
                let t = phase + 2.0 * PI * j as f32 / n as f32;
                offsets.push([r * t.cos(), r * t.sin()]);
            }
            r *= ratio;
            k += 1;
        }
        RetinotopicGrid {
            params: GridParams {
                ratio,
                points_per_ring: n,
                ..*params
            },
            offsets,
        }
    }

    /// The grid for a face `factor` times as large (see [`GridParams::scaled`]).
    pub fn scaled(&self, factor: f32) -> RetinotopicGrid {
        RetinotopicGrid::new(&self.params.scaled(factor))
    }

    pub fn params(&self) -> &GridParams {
        &self.params
    }

    /// Offsets from the centre, the centre `[0, 0]` first.
    pub fn offsets(&self) -> &[[f32; 2]] {
        &self.offsets
    }

    pub fn len(&self) -> usize {
        self.offsets.len()
    }

    /// The number of offsets (a prefix of [`offsets`](Self::offsets)) that holds
    /// the centre and every ring of radius ≤ `radius`, and at least `min_rings` rings.
    pub fn rings_within(&self, radius: f32, min_rings: usize) -> usize {
        let n = self.params.points_per_ring;
        let rings = (self.offsets.len() - 1) / n;
        let mut k = 0;
        let mut r = self.params.r0;
        while k < rings && (k < min_rings || r <= radius * (1.0 + 1e-6)) {
            k += 1;
            r *= self.params.ratio;
        }
        1 + k * n
    }

    pub fn is_empty(&self) -> bool {
        self.offsets.is_empty()
    }
}

impl Default for RetinotopicGrid {
    fn default() -> Self {
        RetinotopicGrid::new(&GridParams::default())
    }
}

/// Where the search may look: positions with `min ≤ p ≤ max` (inclusive),
/// e.g. the pixels at which a jet can be computed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: [f32; 2],
    pub max: [f32; 2],
}

impl Bounds {
    pub fn new(min: [f32; 2], max: [f32; 2]) -> Bounds {
        Bounds { min, max }
    }

    /// `[0, width − 1] × [0, height − 1]`, optionally shrunk by `margin` on each side.
    pub fn image(width: usize, height: usize, margin: f32) -> Bounds {
        Bounds {
            min: [margin, margin],
            max: [width as f32 - 1.0 - margin, height as f32 - 1.0 - margin],
        }
    }

    pub fn unbounded() -> Bounds {
        Bounds {
            min: [f32::NEG_INFINITY; 2],
            max: [f32::INFINITY; 2],
        }
    }

    #[inline]
    pub fn contains(&self, p: [f32; 2]) -> bool {
        p[0] >= self.min[0] && p[0] <= self.max[0] && p[1] >= self.min[1] && p[1] <= self.max[1]
    }

    fn clamp(&self, p: [f32; 2]) -> [f32; 2] {
        [
            p[0].clamp(self.min[0], self.max[0]),
            p[1].clamp(self.min[1], self.max[1]),
        ]
    }
}

/// How the saccadic search runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchParams {
    /// Most grid placements (saccades + the first); the paper's "threshold of
    /// iteration steps". Converged searches typically take 1–5.
    pub max_steps: usize,
    /// Positions are snapped to a lattice of this spacing (pixels) before they are
    /// scored; two grid points on the same lattice site count as one ("visited").
    /// Use 1.0 when the score rounds to whole pixels, 0.5 when it interpolates.
    pub quantum: f32,
    /// Saccades after the first place only the rings within this many times the
    /// last saccade's length (and at least the two innermost): the first placement
    /// has already scored the rim at the grid's density, and a short saccade lands
    /// next to the optimum, not a rim away. 0 (or not finite): the whole grid at
    /// every placement, as in the paper.
    pub follow_up: f32,
}

impl Default for SearchParams {
    fn default() -> Self {
        SearchParams {
            max_steps: 10,
            quantum: 0.5,
            follow_up: 0.0,
        }
    }
}

/// Outcome of [`saccadic_search`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchResult {
    /// Best position found (on the quantum lattice).
    pub position: [f32; 2],
    /// Its score; `f32::NEG_INFINITY` if no point could be scored.
    pub score: f32,
    /// Grid placements made (0 only for empty bounds).
    pub steps: usize,
    /// Calls of the scoring closure.
    pub evaluations: usize,
    /// True when the centre stayed put (false: stopped by `max_steps`).
    pub converged: bool,
}

/// Reusable memory of visited lattice sites: an open-addressing hash set whose
/// slots are invalidated by bumping a generation counter, so starting a search
/// costs nothing and the hot loop never allocates (after the first searches have
/// sized the table).
#[derive(Clone, Debug, Default)]
pub struct SearchScratch {
    keys: Vec<u64>,
    stamps: Vec<u32>,
    generation: u32,
    len: usize,
}

impl SearchScratch {
    pub fn new() -> SearchScratch {
        SearchScratch::default()
    }

    /// Prepares for a search that will insert at most `expected` sites.
    fn begin(&mut self, expected: usize) {
        let want = (expected * 2).next_power_of_two().max(64);
        if self.keys.len() < want {
            self.keys = vec![0; want];
            self.stamps = vec![0; want];
            self.generation = 0;
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            // Wrapped: old stamps could collide with the new generation.
            self.stamps.iter_mut().for_each(|s| *s = 0);
            self.generation = 1;
        }
        self.len = 0;
    }

    /// Inserts a site; false when it was already there.
    #[inline]
    fn insert(&mut self, key: u64) -> bool {
        if self.len * 2 >= self.keys.len() {
            self.grow();
        }
        let mask = self.keys.len() - 1;
        // Fibonacci hashing of the packed (ix, iy) pair.
        let mut i = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32) as usize & mask;
        loop {
            if self.stamps[i] != self.generation {
                self.stamps[i] = self.generation;
                self.keys[i] = key;
                self.len += 1;
                return true;
            }
            if self.keys[i] == key {
                return false;
            }
            i = (i + 1) & mask;
        }
    }

    /// Rare: only when `max_steps` was underestimated by `begin`'s caller.
    fn grow(&mut self) {
        let live: Vec<u64> = (0..self.keys.len())
            .filter(|&i| self.stamps[i] == self.generation)
            .map(|i| self.keys[i])
            .collect();
        let n = self.keys.len() * 2;
        self.keys = vec![0; n];
        self.stamps = vec![0; n];
        self.generation = 1;
        self.len = 0;
        for k in live {
            self.insert(k);
        }
    }
}

/// `v.round() as i32` (half away from zero, saturating, NaN → 0) without the
/// libm call that `round` is on the baseline x86-64 target: a few percent of a
/// frame, once per grid point scored.
#[inline(always)]
fn round_i32(v: f32) -> i32 {
    // 2²³ and above every f32 is an integer already.
    if !(v.abs() < 8_388_608.0) {
        return v as i32;
    }
    let t = v as i32;
    let f = v - t as f32;
    if f >= 0.5 {
        t + 1
    } else if f <= -0.5 {
        t - 1
    } else {
        t
    }
}

#[inline]
fn site(p: [f32; 2], quantum: f32) -> ([f32; 2], u64) {
    let ix = round_i32(p[0] / quantum);
    let iy = round_i32(p[1] / quantum);
    let key = ((ix as u32 as u64) << 32) | iy as u32 as u64;
    ([ix as f32 * quantum, iy as f32 * quantum], key)
}

/// [`saccadic_search_with`] with a fresh scratch (allocates; use the `_with` form
/// in a per-frame loop).
pub fn saccadic_search(
    start: [f32; 2],
    grid: &RetinotopicGrid,
    params: &SearchParams,
    bounds: Bounds,
    score: impl FnMut([f32; 2]) -> f32,
) -> SearchResult {
    let mut scratch = SearchScratch::new();
    saccadic_search_with(&mut scratch, start, grid, params, bounds, score)
}

/// The saccadic search of sec. 2.2: centre `grid` on `start`, score every grid
/// point not scored before, move the centre to the best score seen, repeat until
/// the centre stays or `max_steps` placements were made.
///
/// * Positions are snapped to the `params.quantum` lattice; a lattice site is
///   scored at most once per search ("points already visited in preceding
///   saccades are disregarded").
/// * Points outside `bounds` are skipped; a `start` outside is clamped into them.
/// * A NaN score counts as the worst possible.
/// * Ties keep the current centre, so a flat score stops the search at once.
pub fn saccadic_search_with(
    scratch: &mut SearchScratch,
    start: [f32; 2],
    grid: &RetinotopicGrid,
    params: &SearchParams,
    bounds: Bounds,
    score: impl FnMut([f32; 2]) -> f32,
) -> SearchResult {
    saccadic_search_placing(scratch, start, grid, params, bounds, grid.len(), score)
}

/// [`saccadic_search_with`] whose first placement is only the grid's first `first`
/// offsets (the centre and its inner rings, see [`RetinotopicGrid::rings_within`]):
/// for a start already predicted to within those rings, e.g. from how other points
/// moved. The saccades after it are the same.
pub fn saccadic_search_placing(
    scratch: &mut SearchScratch,
    start: [f32; 2],
    grid: &RetinotopicGrid,
    params: &SearchParams,
    bounds: Bounds,
    first: usize,
    mut score: impl FnMut([f32; 2]) -> f32,
) -> SearchResult {
    let quantum = if params.quantum > 0.0 && params.quantum.is_finite() {
        params.quantum
    } else {
        0.5
    };
    let max_steps = params.max_steps.max(1);
    scratch.begin(max_steps.saturating_mul(grid.len()).min(1 << 20));

    if !(bounds.min[0] <= bounds.max[0] && bounds.min[1] <= bounds.max[1]) {
        // Empty (or NaN) bounds: nothing can be scored.
        return SearchResult {
            position: start,
            score: f32::NEG_INFINITY,
            steps: 0,
            evaluations: 0,
            converged: false,
        };
    }
    let mut centre = site(bounds.clamp(start), quantum).0;
    if !bounds.contains(centre) {
        // Snapping pushed it just outside a bound that is not on the lattice.
        centre = bounds.clamp(centre);
    }
    let mut best = centre;
    let mut best_score = f32::NEG_INFINITY;
    let mut evaluations = 0usize;
    let mut steps = 0usize;
    let mut converged = false;

    // How many of the grid's offsets (a prefix: centre, then ring by ring) a
    // placement uses: all of them at first.
    let mut placed = first.clamp(1, grid.len());
    while steps < max_steps {
        steps += 1;
        let mut moved = false;
        for off in &grid.offsets()[..placed] {
            let raw = [centre[0] + off[0], centre[1] + off[1]];
            let (p, key) = site(raw, quantum);
            if !bounds.contains(p) || !scratch.insert(key) {
                continue;
            }
            let s = score(p);
            evaluations += 1;
            // `>` with NaN is false: a NaN score is never chosen.
            if s > best_score {
                best_score = s;
                best = p;
                moved = true;
            }
        }
        // The first placement always "moves" from −∞ onto some point; after it,
        // staying means no unvisited grid point beat the current centre.
        if steps == 1 {
            moved = best != centre;
        }
        if !moved || best == centre {
            converged = true;
            break;
        }
        if params.follow_up > 0.0 && params.follow_up.is_finite() {
            let saccade = (best[0] - centre[0]).hypot(best[1] - centre[1]);
            placed = grid.rings_within(params.follow_up * saccade, 2);
        }
        centre = best;
    }
    SearchResult {
        position: best,
        score: best_score,
        steps,
        evaluations,
        converged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    fn bump(target: [f32; 2], width: f32) -> impl Fn([f32; 2]) -> f32 {
        move |p| {
            let d2 = (p[0] - target[0]).powi(2) + (p[1] - target[1]).powi(2);
            (-d2 / (2.0 * width * width)).exp()
        }
    }

    #[test]
    fn grid_is_dense_at_centre_and_scales() {
        let g = RetinotopicGrid::default();
        assert_eq!(g.offsets()[0], [0.0, 0.0]);
        assert_eq!(g.len(), 1 + 7 * 8);
        let radii: Vec<f32> = g.offsets().iter().map(|o| o[0].hypot(o[1])).collect();
        assert!(radii.iter().all(|&r| r <= 16.0 + 1e-4));
        // gaps between rings grow outwards
        assert!((radii[9] - radii[1]) < (radii[57 - 1] - radii[57 - 9]));
        // alternate rings are turned by half a step
        let a1 = g.offsets()[1][1].atan2(g.offsets()[1][0]);
        let a2 = g.offsets()[9][1].atan2(g.offsets()[9][0]);
        assert!(a1.abs() < 1e-6 && (a2 - PI / 8.0).abs() < 1e-5);
        let big = g.scaled(2.0);
        assert_eq!(big.len(), g.len());
        for (a, b) in g.offsets().iter().zip(big.offsets()) {
            assert!((2.0 * a[0] - b[0]).abs() < 1e-4 && (2.0 * a[1] - b[1]).abs() < 1e-4);
        }
    }

    #[test]
    fn finds_smooth_maximum_from_far_in_few_steps() {
        let grid = RetinotopicGrid::default();
        let params = SearchParams::default();
        let mut scratch = SearchScratch::new();
        let mut total_evals = 0;
        let mut total_steps = 0;
        let mut runs = 0;
        for k in 0..16 {
            let ang = k as f32 * 0.39;
            for dist in [3.0f32, 8.0, 15.0, 22.0, 28.0] {
                let target = [200.0 + dist * ang.cos(), 150.0 + dist * ang.sin()];
                let f = bump(target, 12.0);
                let r = saccadic_search_with(
                    &mut scratch,
                    [200.0, 150.0],
                    &grid,
                    &params,
                    Bounds::unbounded(),
                    &f,
                );
                let err = (r.position[0] - target[0]).hypot(r.position[1] - target[1]);
                assert!(err <= 0.5, "dist {dist}: error {err} ({r:?})");
                assert!(r.converged);
                assert!(r.steps <= 8, "dist {dist}: {} steps", r.steps);
                total_evals += r.evaluations;
                total_steps += r.steps;
                runs += 1;
            }
        }
        let (e, s) = (
            total_evals as f32 / runs as f32,
            total_steps as f32 / runs as f32,
        );
        eprintln!(
            "saccadic search, smooth bump, 3–28 px: {e:.1} evaluations, {s:.2} steps per search"
        );
        // far fewer than a raster search over ±28 px at 0.5 px (~12 800 points)
        assert!(e < 400.0, "{e} evaluations per search");
    }

    #[test]
    fn a_first_placement_of_the_inner_rings_finds_a_near_maximum_with_fewer_jets() {
        let grid = RetinotopicGrid::default();
        let params = SearchParams {
            follow_up: 2.0,
            ..SearchParams::default()
        };
        let inner = grid.rings_within(2.6, 2);
        assert!(inner < grid.len() / 2);
        let mut scratch = SearchScratch::new();
        for target in [[201.2f32, 149.5], [198.0, 152.5], [205.5, 150.0]] {
            let f = bump(target, 6.0);
            let start = [200.0, 150.0];
            let b = Bounds::unbounded();
            let whole = saccadic_search_with(&mut scratch, start, &grid, &params, b, &f);
            let near = saccadic_search_placing(&mut scratch, start, &grid, &params, b, inner, &f);
            for r in [whole, near] {
                let err = (r.position[0] - target[0]).hypot(r.position[1] - target[1]);
                assert!(err <= 0.5 && r.converged, "{target:?}: {r:?}");
            }
            assert!(
                near.evaluations < whole.evaluations,
                "{near:?} against {whole:?}"
            );
        }
    }

    #[test]
    fn round_i32_is_round_half_away_from_zero() {
        let mut v = vec![
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999997,
            -0.49999997,
            1e9,
            -1e9,
            8_388_607.5,
            -8_388_607.5,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            3e38,
        ];
        v.extend((0..2000).map(|k| (k as f32 - 1000.0) * 0.173_205_08));
        for x in v {
            assert_eq!(round_i32(x), x.round() as i32, "{x}");
        }
    }

    #[test]
    fn never_evaluates_a_point_twice() {
        let grid = RetinotopicGrid::default();
        for q in [0.5f32, 1.0] {
            let params = SearchParams {
                max_steps: 20,
                quantum: q,
                follow_up: 0.0,
            };
            let mut seen = HashSet::new();
            let f = bump([230.0, 120.0], 10.0);
            let r = saccadic_search([200.0, 150.0], &grid, &params, Bounds::unbounded(), |p| {
                assert!(
                    seen.insert((p[0].to_bits(), p[1].to_bits())),
                    "{p:?} scored twice"
                );
                f(p)
            });
            assert_eq!(r.evaluations, seen.len());
            assert!(r.steps >= 2);
        }
    }

    #[test]
    fn rings_within_counts_whole_rings_and_a_floor() {
        let g = RetinotopicGrid::new(&GridParams {
            r0: 1.0,
            ratio: 2.0,
            r_max: 8.0,
            points_per_ring: 6,
        });
        // Rings at 1, 2, 4, 8.
        assert_eq!(g.len(), 1 + 4 * 6);
        assert_eq!(g.rings_within(0.0, 0), 1);
        assert_eq!(g.rings_within(0.0, 2), 1 + 2 * 6);
        assert_eq!(g.rings_within(4.0, 2), 1 + 3 * 6);
        assert_eq!(g.rings_within(3.9, 1), 1 + 2 * 6);
        assert_eq!(g.rings_within(100.0, 2), g.len());
        assert_eq!(g.rings_within(0.0, 9), g.len());
    }

    #[test]
    fn narrowed_follow_up_saccades_end_where_the_whole_grid_does_with_fewer_jets() {
        // The tracker's grid and search; targets near and far (up to three saccades away).
        let tracker = crate::pipeline::TrackerParams::default();
        let grid = RetinotopicGrid::new(&tracker.grid);
        let narrowed = tracker.search;
        assert!(narrowed.follow_up > 0.0);
        let whole = SearchParams {
            follow_up: 0.0,
            ..narrowed
        };
        let (mut evals_whole, mut evals_narrowed) = (0, 0);
        for k in 0..40 {
            let a = k as f32 * 0.7;
            let d = 0.4 + (k % 10) as f32 * 2.5;
            let target = [100.0 + d * a.cos(), 100.0 + d * a.sin()];
            // A feature's similarity falls off over a few pixels.
            let f = bump(target, 4.0);
            let r0 = saccadic_search([100.0, 100.0], &grid, &whole, Bounds::unbounded(), &f);
            let r1 = saccadic_search([100.0, 100.0], &grid, &narrowed, Bounds::unbounded(), &f);
            let miss =
                |r: &SearchResult| (r.position[0] - target[0]).hypot(r.position[1] - target[1]);
            assert!(
                miss(&r0) <= 0.75 && miss(&r1) <= 0.75,
                "{target:?}: {r0:?} {r1:?}"
            );
            evals_whole += r0.evaluations;
            evals_narrowed += r1.evaluations;
        }
        assert!(
            (evals_narrowed as f64) < 0.85 * evals_whole as f64,
            "{evals_narrowed} vs {evals_whole}"
        );
    }

    #[test]
    fn respects_bounds_and_max_steps() {
        let grid = RetinotopicGrid::default();
        let bounds = Bounds::new([100.0, 100.0], [160.0, 140.0]);
        // maximum outside the bounds: the search ends on the nearest edge, never outside
        let f = bump([200.0, 120.0], 20.0);
        let mut outside = 0;
        let r = saccadic_search(
            [120.0, 120.0],
            &grid,
            &SearchParams::default(),
            bounds,
            |p| {
                if !bounds.contains(p) {
                    outside += 1;
                }
                f(p)
            },
        );
        assert_eq!(outside, 0);
        assert!((r.position[0] - 160.0).abs() <= 0.5, "{r:?}");
        // a start outside is clamped inside
        let r2 = saccadic_search([0.0, 0.0], &grid, &SearchParams::default(), bounds, &f);
        assert!(bounds.contains(r2.position));
        // max_steps caps placements; far target, 2 steps only reaches ~2 × 16 px
        let far = bump([300.0, 150.0], 60.0);
        let p = SearchParams {
            max_steps: 2,
            quantum: 0.5,
            ..Default::default()
        };
        let r3 = saccadic_search([200.0, 150.0], &grid, &p, Bounds::unbounded(), &far);
        assert_eq!(r3.steps, 2);
        assert!(!r3.converged);
        assert!(r3.position[0] > 220.0 && r3.position[0] < 240.0, "{r3:?}");
        // nothing in bounds at all
        let empty = Bounds::new([10.0, 10.0], [9.0, 9.0]);
        let r4 = saccadic_search([0.3, 0.3], &grid, &SearchParams::default(), empty, &f);
        assert_eq!(r4.evaluations, 0);
        assert_eq!(r4.score, f32::NEG_INFINITY);
    }

    #[test]
    fn nan_and_flat_scores_are_safe() {
        let grid = RetinotopicGrid::default();
        let r = saccadic_search(
            [50.0, 50.0],
            &grid,
            &SearchParams::default(),
            Bounds::unbounded(),
            |_| 1.0,
        );
        assert_eq!(r.position, [50.0, 50.0]);
        assert_eq!(r.steps, 1);
        assert!(r.converged);
        let f = bump([60.0, 50.0], 10.0);
        let r = saccadic_search(
            [50.0, 50.0],
            &grid,
            &SearchParams::default(),
            Bounds::unbounded(),
            |p| {
                if p[1] > 50.0 {
                    f32::NAN
                } else {
                    f(p)
                }
            },
        );
        assert!(r.score.is_finite() && r.position[1] <= 50.0);
    }
}
