//! Grasp quality from the final contacts: force closure, the Ferrari–Canny ε metric,
//! whether the object's weight is held, and the largest disturbance the grasp resists.
//!
//! Each contact is a point contact with Coulomb friction: it pushes along its normal
//! (into the object) and rubs up to μ times that push. The friction cone is replaced by
//! a pyramid of [`CONE_EDGES`] edges inscribed in it (in the plane, the cone's two
//! edges are exact), so a grasp this module calls force-closed is force-closed with
//! the true cone; near the boundary it may call a closed grasp open.
//!
//! A contact's primitive wrenches are its edges' forces with unit normal part, each
//! with its torque about the object's centre of mass divided by a stated length
//! (so that forces and torques share a unit). The grasp is force-closed when the
//! origin lies strictly inside their convex hull; ε is the radius of the largest
//! ball about the origin inside that hull (Ferrari and Canny, 1992, with the sum of
//! normal forces bounded by 1), and 0 when the grasp is not closed.
//!
//! The disturbance limits are linear programs with physical bounds: each contact can
//! push at most as hard as it pushes at the end of the grasp (its `max_normal_force`),
//! which is what the fingers' controllers hold. A load is held when some contact
//! forces within those bounds and the friction pyramids balance it.

use rand::{Rng, SeedableRng};
use rustc_hash::FxHashMap;

use super::lp::{maximise, Outcome, Relation, Row};

/// Edges of the pyramid that stands in for a spatial friction cone.
pub const CONE_EDGES: usize = 8;

/// Hull size beyond which ε is not computed (a hand's few dozen wrenches give a few
/// thousand facets; this bound is for hostile input).
pub const MAX_FACETS: usize = 2_000_000;

/// Wrenches beyond which nothing is computed.
pub const MAX_WRENCHES: usize = 4096;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QualityError {
    #[error("{0} contact wrenches are more than the {MAX_WRENCHES} this analysis takes")]
    TooManyWrenches(usize),
    #[error("the convex hull of the contact wrenches has more than {MAX_FACETS} facets")]
    TooManyFacets,
    #[error("a contact wrench is not finite")]
    NotFinite,
    #[error("the linear program of the disturbance limits did not converge")]
    NoConvergence,
    #[error("the contact wrenches are too nearly degenerate for their convex hull")]
    Degenerate,
}

/// A point contact on the object, in any frame fixed to the hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact<const N: usize> {
    pub point: [f64; N],
    /// Unit, pointing into the object: the direction the finger pushes.
    pub normal: [f64; N],
    pub mu: f64,
    /// The largest normal force the contact can give (N).
    pub max_normal_force: f64,
}

/// The primitive wrenches of a set of contacts and which contact each belongs to.
/// `D` is the wrench dimension: 3 in the plane (Fx, Fy, τz), 6 in space.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Wrenches<const D: usize> {
    pub wrenches: Vec<[f64; D]>,
    pub contact_of: Vec<usize>,
    pub max_normal_force: Vec<f64>,
}

/// Planar contacts' wrenches (Fx, Fy, τz / length) about `centre`.
pub fn planar_wrenches(contacts: &[Contact<2>], centre: [f64; 2], length: f64) -> Wrenches<3> {
    let mut out = Wrenches::default();
    for (i, c) in contacts.iter().enumerate() {
        let n = c.normal;
        let t = [-n[1], n[0]];
        let r = [c.point[0] - centre[0], c.point[1] - centre[1]];
        let sides: &[f64] = if c.mu > 0.0 { &[1.0, -1.0] } else { &[0.0] };
        for s in sides {
            let f = [n[0] + s * c.mu * t[0], n[1] + s * c.mu * t[1]];
            let torque = r[0] * f[1] - r[1] * f[0];
            out.wrenches.push([f[0], f[1], torque / length]);
            out.contact_of.push(i);
        }
        out.max_normal_force.push(c.max_normal_force);
    }
    out
}

/// Spatial contacts' wrenches (F, τ / length) about `centre`.
pub fn spatial_wrenches(contacts: &[Contact<3>], centre: [f64; 3], length: f64) -> Wrenches<6> {
    let mut out = Wrenches::default();
    for (i, c) in contacts.iter().enumerate() {
        let n = c.normal;
        // Any two unit tangents orthogonal to n and to each other.
        let helper = if n[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let t1 = unit(cross(n, helper));
        let t2 = cross(n, t1);
        let r = [0, 1, 2].map(|k| c.point[k] - centre[k]);
        let edges = if c.mu > 0.0 { CONE_EDGES } else { 1 };
        for e in 0..edges {
            let angle = std::f64::consts::TAU * e as f64 / CONE_EDGES as f64;
            let (s, co) = angle.sin_cos();
            let mu = if c.mu > 0.0 { c.mu } else { 0.0 };
            let f = [0, 1, 2].map(|k| n[k] + mu * (co * t1[k] + s * t2[k]));
            let tau = cross(r, f);
            out.wrenches.push([
                f[0],
                f[1],
                f[2],
                tau[0] / length,
                tau[1] / length,
                tau[2] / length,
            ]);
            out.contact_of.push(i);
        }
        out.max_normal_force.push(c.max_normal_force);
    }
    out
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    a.map(|v| v / l)
}

fn dot<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// Whether contact forces within the normal-force bounds and the friction pyramids
/// balance `load`, a wrench applied to the object in the units of [`Wrenches`].
pub fn holds<const D: usize>(w: &Wrenches<D>, load: [f64; D]) -> Result<bool, QualityError> {
    Ok(resist(w, load, None)?.is_some())
}

/// The largest load along `direction` (a wrench, usually a unit force) that the
/// contacts resist on top of `load`, within their normal-force bounds: None when
/// `load` alone is not held.
pub fn max_disturbance<const D: usize>(
    w: &Wrenches<D>,
    load: [f64; D],
    direction: [f64; D],
) -> Result<Option<f64>, QualityError> {
    if !holds(w, load)? {
        return Ok(None);
    }
    resist(w, load, Some(direction))
}

/// The LP behind [`holds`] and [`max_disturbance`]. Variables: one per primitive
/// wrench (its normal force), then the disturbance's size t when there is a
/// direction. Σ λ w + t·direction = −load, and per contact Σ λ ≤ its bound; the
/// objective is t (or nothing). None when infeasible.
fn resist<const D: usize>(
    w: &Wrenches<D>,
    load: [f64; D],
    direction: Option<[f64; D]>,
) -> Result<Option<f64>, QualityError> {
    check(w)?;
    let k = w.wrenches.len();
    let extra = usize::from(direction.is_some());
    let mut rows: Vec<Row> = (0..D)
        .map(|r| {
            let mut a: Vec<f64> = w.wrenches.iter().map(|x| x[r]).collect();
            a.extend(direction.map(|d| d[r]));
            Row {
                a,
                relation: Relation::Equal,
                b: -load[r],
            }
        })
        .collect();
    for (i, &bound) in w.max_normal_force.iter().enumerate() {
        let mut a: Vec<f64> = w
            .contact_of
            .iter()
            .map(|&c| if c == i { 1.0 } else { 0.0 })
            .collect();
        a.resize(k + extra, 0.0);
        rows.push(Row {
            a,
            relation: Relation::AtMost,
            b: bound.max(0.0),
        });
    }
    let mut c = vec![0.0; k + extra];
    if extra == 1 {
        c[k] = 1.0;
    }
    match maximise(&c, &rows) {
        Outcome::Optimal { value, .. } => Ok(Some(value)),
        Outcome::Infeasible => Ok(None),
        // The forces are bounded, so t is too unless the direction is zero.
        Outcome::Unbounded => Ok(Some(f64::INFINITY)),
        Outcome::GaveUp => Err(QualityError::NoConvergence),
    }
}

fn check<const D: usize>(w: &Wrenches<D>) -> Result<(), QualityError> {
    if w.wrenches.len() > MAX_WRENCHES {
        return Err(QualityError::TooManyWrenches(w.wrenches.len()));
    }
    if !w.wrenches.iter().flatten().all(|v| v.is_finite())
        || !w.max_normal_force.iter().all(|v| v.is_finite())
    {
        return Err(QualityError::NotFinite);
    }
    Ok(())
}

/// Ferrari–Canny ε of the wrenches: the distance from the origin to the boundary of
/// their convex hull when the origin is strictly inside (force closure), else 0.
pub fn epsilon<const D: usize>(w: &Wrenches<D>) -> Result<f64, QualityError> {
    check(w)?;
    inradius(&w.wrenches)
}

/// The distance from the origin to the boundary of the convex hull of `points`, or 0
/// when the origin is not strictly inside it (or the hull is not full-dimensional).
///
/// Quickhull with simplicial facets: start from a simplex of D + 1 points, and add the
/// farthest point outside some facet until none is outside. A point within the
/// tolerance of a facet's plane counts as inside, so coplanar points are dropped and
/// flat regions stay triangulated, which leaves the distance unchanged.
pub fn inradius<const D: usize>(points: &[[f64; D]]) -> Result<f64, QualityError> {
    inradius_within(points).map(|(radius, _)| radius)
}

/// [`inradius`], and how far it may be from the exact distance: as far as the hull
/// let a point lie outside it ([`OUTSIDE_TOLERANCES`] of its tolerance), and where
/// the points had to be joggled, the joggle's length as well.
pub fn inradius_within<const D: usize>(points: &[[f64; D]]) -> Result<(f64, f64), QualityError> {
    let scale = points.iter().flatten().fold(0.0_f64, |s, v| s.max(v.abs()));
    if scale == 0.0 || points.len() <= D {
        return Ok((0.0, 0.0));
    }
    // A hull every point lies inside is the answer; one that leaves a point outside
    // was spoilt by rounding on nearly flat facets, and a coarser tolerance (which
    // merges them) is tried before giving up.
    for relative in HULL_TOLERANCES {
        if let Some(radius) = quickhull(points, relative * scale)? {
            return Ok((radius, OUTSIDE_TOLERANCES * relative * scale));
        }
    }
    // Every hull was spoilt: many nearly coplanar wrenches, as from a cylinder
    // lying on the palm or dropped deep into the hand. Where the origin is not
    // inside, ε is 0 whatever the hull, and linear programming says so without one.
    if !closed_by_lp(points) {
        return Ok((0.0, 0.0));
    }
    // Otherwise joggle, as Qhull's QJ does: move every coordinate by a fixed
    // pseudo-random amount below `relative` × the largest, which puts the points in
    // general position, and build that hull at the finest tolerance. Its ε is the
    // true one to within the joggle's length, √D × that amount.
    for relative in JOGGLES {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(JOGGLE_SEED);
        let joggled: Vec<[f64; D]> = points
            .iter()
            .map(|p| p.map(|v| v + relative * scale * rng.gen_range(-1.0..1.0)))
            .collect();
        if let Some(radius) = quickhull(&joggled, HULL_TOLERANCES[0] * scale)? {
            let joggle = (D as f64).sqrt() * relative * scale;
            return Ok((
                radius,
                joggle + OUTSIDE_TOLERANCES * HULL_TOLERANCES[0] * scale,
            ));
        }
    }
    Err(QualityError::Degenerate)
}

/// The joggles [`inradius`] tries, relative to the largest coordinate, when no
/// hull of the points themselves is sound; the smallest first.
const JOGGLES: [f64; 5] = [1e-10, 1e-9, 1e-8, 1e-7, 1e-6];

/// Joggles are the same on every run, so that ε is.
const JOGGLE_SEED: u64 = 0x51ab;

/// The relative tolerances [`inradius`] tries in turn. The finest comes first: a
/// coarse one calls a point within it of a facet inside, and where that facet's
/// neighbours see the point the new facets leave a hole (an asymmetric grasp of the
/// cylinder left a point 0.14 N outside at 1e-9 and none at 1e-12, where ε equals
/// Qhull's to 1e-15).
const HULL_TOLERANCES: [f64; 4] = [1e-12, 1e-9, 1e-7, 1e-5];

/// How many tolerances outside its hull a point may lie before the hull counts as
/// spoilt: a hull's distance is true to this many tolerances.
const OUTSIDE_TOLERANCES: f64 = 100.0;

/// [`inradius`] at one tolerance: None when the hull it builds leaves a point
/// outside by more than [`OUTSIDE_TOLERANCES`].
fn quickhull<const D: usize>(points: &[[f64; D]], tol: f64) -> Result<Option<f64>, QualityError> {
    let Some(simplex) = initial_simplex(points, tol) else {
        return Ok(Some(0.0));
    };
    let mut interior = [0.0; D];
    for &i in &simplex {
        for (c, p) in interior.iter_mut().zip(&points[i]) {
            *c += p / (D + 1) as f64;
        }
    }
    let mut facets: Vec<Facet<D>> = Vec::new();
    for skip in 0..=D {
        let mut verts = [0; D];
        let others = simplex
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != skip)
            .map(|(_, &v)| v);
        for (slot, v) in verts.iter_mut().zip(others) {
            *slot = v;
        }
        // Vertices are kept sorted, so that a ridge has one key from either side.
        verts.sort_unstable();
        // A simplex's facets are never degenerate: its points were chosen apart.
        if let Some(f) = Facet::new(verts, points, &interior) {
            facets.push(f);
        }
    }
    if facets.len() != D + 1 {
        return Ok(Some(0.0));
    }
    let mut pending: Vec<usize> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        if simplex.contains(&i) {
            continue;
        }
        if let Some(f) = facets.iter_mut().find(|f| f.distance(p) > tol) {
            f.outside.push(i);
        }
    }
    pending.extend((0..facets.len()).filter(|&f| !facets[f].outside.is_empty()));
    let mut alive: Vec<usize> = (0..facets.len()).collect();
    // Reused by every step, so that they are allocated (and the map grown) once.
    let mut visible: Vec<usize> = Vec::new();
    let mut ridges: FxHashMap<[usize; D], u32> = FxHashMap::default();
    let mut order: Vec<[usize; D]> = Vec::new();
    let mut orphans: Vec<usize> = Vec::new();

    while let Some(fi) = pending.pop() {
        if !facets[fi].alive || facets[fi].outside.is_empty() {
            continue;
        }
        let far = *facets[fi]
            .outside
            .iter()
            .max_by(|&&a, &&b| {
                let f = &facets[fi];
                f.distance(&points[a]).total_cmp(&f.distance(&points[b]))
            })
            .expect("a pending facet has outside points");
        let p = &points[far];
        visible.clear();
        visible.extend(
            alive
                .iter()
                .copied()
                .filter(|&f| facets[f].distance(p) > tol),
        );
        // A ridge (a facet's sorted vertices but one, usize::MAX appended) on the
        // horizon belongs to exactly one visible facet. Ridges are taken in the order
        // first seen, so the triangulation (and ε's last bits) are the same each run.
        ridges.clear();
        order.clear();
        orphans.clear();
        for &f in &visible {
            let verts = facets[f].verts;
            for skip in 0..D {
                let mut ridge = [usize::MAX; D];
                let mut slot = 0;
                for (k, &v) in verts.iter().enumerate() {
                    if k != skip {
                        ridge[slot] = v;
                        slot += 1;
                    }
                }
                let count = ridges.entry(ridge).or_default();
                if *count == 0 {
                    order.push(ridge);
                }
                *count += 1;
            }
            facets[f].alive = false;
            orphans.extend(facets[f].outside.drain(..).filter(|&o| o != far));
        }
        alive.retain(|&f| facets[f].alive);
        let first_new = facets.len();
        for &ridge in &order {
            if ridges[&ridge] != 1 {
                continue;
            }
            let mut verts = ridge;
            verts[D - 1] = far;
            verts.sort_unstable();
            if let Some(f) = Facet::new(verts, points, &interior) {
                alive.push(facets.len());
                facets.push(f);
            }
            if facets.len() > MAX_FACETS {
                return Err(QualityError::TooManyFacets);
            }
        }
        for &o in &orphans {
            if let Some(f) = facets[first_new..]
                .iter_mut()
                .find(|f| f.distance(&points[o]) > tol)
            {
                f.outside.push(o);
            }
        }
        pending.extend((first_new..facets.len()).filter(|&f| !facets[f].outside.is_empty()));
    }
    let sound = alive.iter().all(|&f| {
        points
            .iter()
            .all(|p| facets[f].distance(p) <= OUTSIDE_TOLERANCES * tol)
    });
    if !sound {
        return Ok(None);
    }
    let nearest = alive
        .iter()
        .map(|&f| facets[f].offset)
        .fold(f64::INFINITY, f64::min);
    Ok(Some(if nearest > tol { nearest } else { 0.0 }))
}

/// A hull facet: its D vertices (sorted) and its plane n·x = offset, n the outward unit normal.
struct Facet<const D: usize> {
    verts: [usize; D],
    normal: [f64; D],
    offset: f64,
    outside: Vec<usize>,
    alive: bool,
}

impl<const D: usize> Facet<D> {
    fn new(verts: [usize; D], points: &[[f64; D]], interior: &[f64; D]) -> Option<Self> {
        let origin = points[verts[0]];
        let mut rows = [[0.0; D]; D];
        for (row, &v) in rows.iter_mut().zip(&verts[1..]) {
            let p = &points[v];
            for k in 0..D {
                row[k] = p[k] - origin[k];
            }
        }
        let mut normal = null_vector(&mut rows[..D - 1])?;
        let scale = 1.0 / dot(&normal, &normal).sqrt();
        normal.iter_mut().for_each(|v| *v *= scale);
        let mut offset = dot(&normal, &origin);
        if dot(&normal, interior) > offset {
            normal.iter_mut().for_each(|v| *v = -*v);
            offset = -offset;
        }
        Some(Facet {
            verts,
            normal,
            offset,
            outside: Vec::new(),
            alive: true,
        })
    }

    fn distance(&self, p: &[f64; D]) -> f64 {
        dot(&self.normal, p) - self.offset
    }
}

/// A nonzero vector orthogonal to the D − 1 rows, by Gaussian elimination with
/// partial pivoting and back substitution; None when the rows are (numerically)
/// dependent. It runs once per hull facet, most of a hull's work.
fn null_vector<const D: usize>(rows: &mut [[f64; D]]) -> Option<[f64; D]> {
    let mut size = 0.0_f64;
    for row in rows.iter() {
        for v in row {
            size = size.max(v.abs());
        }
    }
    if size == 0.0 {
        return None;
    }
    // pivot_col[r]: the column of row r's pivot; the one column left without a
    // pivot is free and set to 1.
    let mut pivot_col = [usize::MAX; D];
    let mut free = None;
    let mut next = 0;
    for c in 0..D {
        let mut best = None;
        let mut largest = 1e-13 * size;
        for (r, row) in rows.iter().enumerate().skip(next) {
            let v = row[c].abs();
            if v > largest {
                largest = v;
                best = Some(r);
            }
        }
        let Some(r) = best else {
            if free.is_some() {
                return None;
            }
            free = Some(c);
            continue;
        };
        rows.swap(next, r);
        let pivot = rows[next];
        let inv = 1.0 / pivot[c];
        // Only the rows below, and every column: full-width rows of a constant
        // length compile to straight-line code, which is most of a facet's cost.
        for row in rows[next + 1..].iter_mut() {
            let f = row[c] * inv;
            for k in 0..D {
                row[k] -= f * pivot[k];
            }
        }
        pivot_col[next] = c;
        next += 1;
    }
    let free = free?;
    let mut x = [0.0; D];
    x[free] = 1.0;
    // Upwards: a row's pivot columns to its right are solved already.
    for r in (0..next).rev() {
        let c = pivot_col[r];
        let row = &rows[r];
        let mut sum = 0.0;
        for k in c + 1..D {
            sum += row[k] * x[k];
        }
        if free < c {
            sum += row[free];
        }
        x[c] = -sum / row[c];
    }
    Some(x)
}

/// D + 1 affinely independent points, each the farthest from the affine span of those
/// before (Gram–Schmidt on their differences); None when the points span less.
fn initial_simplex<const D: usize>(points: &[[f64; D]], tol: f64) -> Option<Vec<usize>> {
    let mut centroid = [0.0; D];
    for p in points {
        for (c, v) in centroid.iter_mut().zip(p) {
            *c += v / points.len() as f64;
        }
    }
    let sq =
        |p: &[f64; D], q: &[f64; D]| -> f64 { p.iter().zip(q).map(|(a, b)| (a - b).powi(2)).sum() };
    let first = (0..points.len())
        .max_by(|&a, &b| sq(&points[a], &centroid).total_cmp(&sq(&points[b], &centroid)))?;
    let mut chosen = vec![first];
    let mut basis: Vec<[f64; D]> = Vec::new();
    let residual = |p: &[f64; D], basis: &[[f64; D]]| -> [f64; D] {
        let mut r = [0.0; D];
        for (r, (a, b)) in r.iter_mut().zip(p.iter().zip(&points[first])) {
            *r = a - b;
        }
        for b in basis {
            let f = dot(&r, b);
            for (r, b) in r.iter_mut().zip(b) {
                *r -= f * b;
            }
        }
        r
    };
    for _ in 0..D {
        let (best, r) = points
            .iter()
            .enumerate()
            .map(|(i, p)| (i, residual(p, &basis)))
            .max_by(|a, b| dot(&a.1, &a.1).total_cmp(&dot(&b.1, &b.1)))?;
        let length = dot(&r, &r).sqrt();
        if length <= tol * 10.0 {
            return None;
        }
        basis.push(r.map(|v| v / length));
        chosen.push(best);
    }
    Some(chosen)
}

/// Force closure by linear programming, independent of the hull: the origin is
/// inside the hull exactly when the wrenches span the space and some strictly
/// positive combination of all of them is zero. Maximise s with Σ λ w = 0,
/// Σ λ = 1, λ_i ≥ s. The tests check the hull against it; [`inradius`] falls back
/// on it where no hull is sound.
pub(crate) fn closed_by_lp<const D: usize>(w: &[[f64; D]]) -> bool {
    let k = w.len();
    use super::lp::{maximise, Outcome, Relation, Row};
    let mut rows: Vec<Row> = (0..D)
        .map(|r| Row {
            a: w.iter().map(|x| x[r]).chain([0.0]).collect(),
            relation: Relation::Equal,
            b: 0.0,
        })
        .collect();
    rows.push(Row {
        a: vec![1.0; k].into_iter().chain([0.0]).collect(),
        relation: Relation::Equal,
        b: 1.0,
    });
    for i in 0..k {
        let mut a = vec![0.0; k + 1];
        a[i] = -1.0;
        a[k] = 1.0;
        rows.push(Row {
            a,
            relation: Relation::AtMost,
            b: 0.0,
        });
    }
    let mut c = vec![0.0; k + 1];
    c[k] = 1.0;
    let positive = match maximise(&c, &rows) {
        Outcome::Optimal { value, .. } => value > 1e-9,
        _ => false,
    };
    let full_rank = {
        let scale = w.iter().flatten().fold(0.0_f64, |s, v| s.max(v.abs()));
        initial_simplex(w, 1e-11 * scale).is_some()
    };
    positive && full_rank
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two sets of forty wrenches from free cylinders that the fingers pulled in
    /// (tests/data): on both, every hull tolerance leaves a point outside. The
    /// open one (the origin 0.72 outside Qhull's nearest facet) is settled by linear
    /// programming, the closed one by the joggled hull, whose ε is Qhull's
    /// (scipy.spatial.ConvexHull: 0.3791663957755742) to 1e-9.
    #[test]
    fn hulls_spoilt_at_every_tolerance_are_still_judged() {
        let load = |text: &str| -> Vec<[f64; 6]> { serde_json::from_str(text).unwrap() };
        let open = load(include_str!("../../tests/data/hull-spoilt-open.json"));
        let closed = load(include_str!("../../tests/data/hull-spoilt-closed.json"));
        for points in [&open, &closed] {
            let scale = points.iter().flatten().fold(0.0_f64, |s, v| s.max(v.abs()));
            for relative in HULL_TOLERANCES {
                assert_eq!(quickhull(points, relative * scale).unwrap(), None);
            }
        }
        assert!(!closed_by_lp(&open));
        assert_eq!(inradius(&open).unwrap(), 0.0);
        assert!(closed_by_lp(&closed));
        let eps = inradius(&closed).unwrap();
        assert!((eps - 0.3791663957755742).abs() < 1e-9, "{eps}");
    }

    fn planar(points: &[([f64; 2], [f64; 2])], mu: f64) -> Wrenches<3> {
        let contacts: Vec<Contact<2>> = points
            .iter()
            .map(|&(point, normal)| Contact {
                point,
                normal,
                mu,
                max_normal_force: 10.0,
            })
            .collect();
        planar_wrenches(&contacts, [0.0, 0.0], 1.0)
    }

    /// Every supporting hyperplane through D of the points, by brute force: the
    /// inradius is the nearest one's distance when the origin is inside all.
    fn brute_inradius<const D: usize>(points: &[[f64; D]]) -> f64 {
        let n = points.len();
        let mut best = f64::INFINITY;
        let mut pick: Vec<usize> = (0..D).collect();
        loop {
            let mut rows = [[0.0; D]; D];
            for (row, &v) in rows.iter_mut().zip(&pick[1..]) {
                for (r, (p, o)) in row.iter_mut().zip(points[v].iter().zip(&points[pick[0]])) {
                    *r = p - o;
                }
            }
            if let Some(mut normal) = null_vector(&mut rows[..D - 1]) {
                let l = dot(&normal, &normal).sqrt();
                normal.iter_mut().for_each(|v| *v /= l);
                let offset = dot(&normal, &points[pick[0]]);
                let side: Vec<f64> = points.iter().map(|p| dot(&normal, p) - offset).collect();
                let tol = 1e-9;
                if side.iter().all(|&s| s <= tol) {
                    best = best.min(offset);
                } else if side.iter().all(|&s| s >= -tol) {
                    best = best.min(-offset);
                }
            }
            // Next combination of D out of n.
            let mut i = D;
            loop {
                if i == 0 {
                    return best.max(0.0);
                }
                i -= 1;
                if pick[i] < n - D + i {
                    break;
                }
            }
            pick[i] += 1;
            for j in i + 1..D {
                pick[j] = pick[j - 1] + 1;
            }
        }
    }

    #[test]
    fn force_closure_by_the_hull_equals_force_closure_by_lp() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let (mut closed, mut open) = (0, 0);
        for round in 0..300 {
            let contacts: Vec<Contact<3>> = (0..rng.gen_range(2..7))
                .map(|_| {
                    let n = unit(std::array::from_fn(|_| rng.gen_range(-1.0..1.0)));
                    // On a box-ish body: points off the normal's line, so torques vary.
                    let p: [f64; 3] = std::array::from_fn(|k| -n[k] + rng.gen_range(-0.3..0.3));
                    Contact {
                        point: p,
                        normal: n,
                        mu: [0.0, 0.2, 0.5, 1.0][round % 4],
                        max_normal_force: 1.0,
                    }
                })
                .collect();
            let w = spatial_wrenches(&contacts, [0.0; 3], 1.0);
            let by_hull = epsilon(&w).unwrap() > 0.0;
            assert_eq!(by_hull, closed_by_lp(&w.wrenches), "round {round}");
            if by_hull {
                closed += 1;
            } else {
                open += 1;
            }
        }
        assert!(closed > 30 && open > 30, "{closed} closed, {open} open");
    }

    #[test]
    fn non_finite_and_oversized_wrench_sets_are_refused() {
        let mut w = planar(&[([1.0, 0.0], [-1.0, 0.0])], 0.5);
        w.wrenches[0][2] = f64::NAN;
        assert_eq!(epsilon(&w), Err(QualityError::NotFinite));
        assert_eq!(
            max_disturbance(&w, [0.0; 3], [1.0, 0.0, 0.0]),
            Err(QualityError::NotFinite)
        );
        let mut w = planar(&[([1.0, 0.0], [-1.0, 0.0])], 0.5);
        w.max_normal_force[0] = f64::INFINITY;
        assert_eq!(holds(&w, [0.0; 3]), Err(QualityError::NotFinite));
        let many = vec![([1.0, 0.0], [-1.0, 0.0]); MAX_WRENCHES / 2 + 1];
        let w = planar(&many, 0.5);
        assert_eq!(
            epsilon(&w),
            Err(QualityError::TooManyWrenches(MAX_WRENCHES + 2))
        );
    }

    #[test]
    fn null_vectors_are_orthogonal_to_their_rows_wherever_the_free_column_is() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for round in 0..300 {
            let mut rows = [[0.0; 6]; 5];
            for row in &mut rows {
                *row = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
            }
            // Some rounds put the free column anywhere: a zero column, or a column
            // twice the one before it (free, with nonzeros in the pivot rows).
            let at = round % 6;
            match round % 3 {
                0 => rows.iter_mut().for_each(|r| r[at] = 0.0),
                1 if at > 0 => rows.iter_mut().for_each(|r| r[at] = 2.0 * r[at - 1]),
                _ => {}
            }
            let kept = rows;
            let x = null_vector(&mut rows[..]).unwrap();
            let norm = dot(&x, &x).sqrt();
            for r in &kept {
                assert!(dot(r, &x).abs() < 1e-12 * norm, "round {round}");
            }
            if round % 3 == 0 {
                assert!((x[at].abs() - norm).abs() < 1e-12 * norm);
            }
        }
        let mut dependent = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]];
        assert_eq!(null_vector(&mut dependent[..]), None);
    }

    #[test]
    fn the_cross_polytope_and_the_cube_have_their_inradius() {
        fn cross_polytope<const D: usize>() -> Vec<[f64; D]> {
            (0..2 * D)
                .map(|k| {
                    let mut p = [0.0; D];
                    p[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
                    p
                })
                .collect()
        }
        for (got, d) in [
            (inradius(&cross_polytope::<3>()).unwrap(), 3.0),
            (inradius(&cross_polytope::<6>()).unwrap(), 6.0),
        ] {
            assert!((got - 1.0 / f64::sqrt(d)).abs() < 1e-12, "{got}");
        }
        let cube: Vec<[f64; 6]> = (0..64)
            .map(|k: usize| std::array::from_fn(|j| if k >> j & 1 == 1 { 2.0 } else { -2.0 }))
            .collect();
        assert!((inradius(&cube).unwrap() - 2.0).abs() < 1e-12);
        // Shifted so that the origin sits on a face, then outside: 0.
        let on_face: Vec<[f64; 6]> = cube.iter().map(|p| p.map(|v| v + 2.0)).collect();
        assert_eq!(inradius(&on_face).unwrap(), 0.0);
        let beyond: Vec<[f64; 6]> = cube.iter().map(|p| p.map(|v| v + 3.0)).collect();
        assert_eq!(inradius(&beyond).unwrap(), 0.0);
    }

    #[test]
    fn quickhull_agrees_with_every_supporting_plane() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for round in 0..60 {
            let n = rng.gen_range(4..14);
            let shift = rng.gen_range(-0.4..0.4);
            let p3: Vec<[f64; 3]> = (0..n)
                .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0) + shift))
                .collect();
            let (a, b) = (inradius(&p3).unwrap(), brute_inradius(&p3));
            assert!((a - b).abs() < 1e-9, "3D round {round}: {a} vs {b}");
            let n = rng.gen_range(7..12);
            let p6: Vec<[f64; 6]> = (0..n)
                .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0) + shift / 4.0))
                .collect();
            let (a, b) = (inradius(&p6).unwrap(), brute_inradius(&p6));
            assert!((a - b).abs() < 1e-9, "6D round {round}: {a} vs {b}");
        }
    }

    #[test]
    fn points_on_a_lattice_with_many_coplanar_faces() {
        // The 3×3×3 grid centred on the origin: a cube of inradius 1 with points on
        // every face, edge and corner.
        let grid: Vec<[f64; 3]> = (0..27)
            .map(|k| [k % 3, k / 3 % 3, k / 9].map(|v| v as f64 - 1.0))
            .collect();
        assert!((inradius(&grid).unwrap() - 1.0).abs() < 1e-12);
    }

    /// Two contacts on a circle whose chord makes the angle α with both normals close
    /// the grasp exactly when μ > tan α (the chord must lie inside both cones).
    #[test]
    fn two_contacts_on_a_circle_close_when_mu_exceeds_tan_alpha() {
        for alpha_deg in [0.0_f64, 10.0, 25.0, 40.0] {
            let a = alpha_deg.to_radians();
            let (s, c) = a.sin_cos();
            let contacts = [([c, s], [-c, -s]), ([-c, s], [c, -s])];
            let bound = a.tan();
            for (mu, closed) in [
                (bound * 1.05 + 1e-3, true),
                (bound * 0.95, false),
                (0.0, false),
            ] {
                let e = epsilon(&planar(&contacts, mu)).unwrap();
                assert_eq!(e > 0.0, closed, "α {alpha_deg}°, μ {mu}: ε {e}");
            }
        }
    }

    #[test]
    fn frictionless_contacts_need_four_in_the_plane_and_three_never_close() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let three: Vec<([f64; 2], [f64; 2])> = (0..3)
                .map(|_| {
                    let t: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
                    ([t.cos(), t.sin()], [-t.cos(), -t.sin()])
                })
                .collect();
            assert_eq!(epsilon(&planar(&three, 0.0)).unwrap(), 0.0);
            let spatial: Vec<Contact<3>> = (0..3)
                .map(|_| {
                    let n = unit(std::array::from_fn(|_| rng.gen_range(-1.0..1.0)));
                    Contact {
                        point: n.map(|v| -v),
                        normal: n,
                        mu: 0.0,
                        max_normal_force: 1.0,
                    }
                })
                .collect();
            assert_eq!(
                epsilon(&spatial_wrenches(&spatial, [0.0; 3], 1.0)).unwrap(),
                0.0
            );
        }
        // A box pinned by four in a pinwheel: force-closed, and the hull is the
        // tetrahedron of the four wrenches, whose inradius brute force gives.
        let box4 = [
            ([1.0, 0.5], [-1.0, 0.0]),
            ([-1.0, -0.5], [1.0, 0.0]),
            ([0.5, 1.0], [0.0, -1.0]),
            ([-0.5, -1.0], [0.0, 1.0]),
        ];
        let w = planar(&box4, 0.0);
        let e = epsilon(&w).unwrap();
        assert!(
            e > 0.1 && (e - brute_inradius(&w.wrenches)).abs() < 1e-12,
            "{e}"
        );
    }

    #[test]
    fn a_sphere_needs_three_point_contacts() {
        let sphere = |angles: &[f64], mu: f64| {
            let contacts: Vec<Contact<3>> = angles
                .iter()
                .map(|&t| Contact {
                    point: [t.cos(), t.sin(), 0.0],
                    normal: [-t.cos(), -t.sin(), 0.0],
                    mu,
                    max_normal_force: 1.0,
                })
                .collect();
            epsilon(&spatial_wrenches(&contacts, [0.0; 3], 1.0)).unwrap()
        };
        let pi = std::f64::consts::PI;
        // Two antipodal point contacts cannot resist a torque about their axis,
        // however rough.
        for mu in [0.2, 1.0, 5.0] {
            assert_eq!(sphere(&[0.0, pi], mu), 0.0);
        }
        let three = [0.0, 2.0 * pi / 3.0, 4.0 * pi / 3.0];
        assert!(sphere(&three, 0.3) > 0.0);
        assert_eq!(sphere(&three, 0.0), 0.0);
        // More friction, a larger ball.
        assert!(sphere(&three, 0.6) > sphere(&three, 0.3));
    }

    /// A box squeezed between two antipodal contacts at (±a, 0), each pushing with
    /// up to N, friction μ, weight m·g along −y: held when 2μN ≥ m·g; downwards it
    /// takes 2μN − m·g more, upwards 2μN + m·g. The torque balance makes each contact
    /// carry half the weight, so each must push at least m·g / 2μ; along ±x the far
    /// contact pushes N back against the near one's least push: N − m·g / 2μ.
    #[test]
    fn a_squeezed_box_resists_what_statics_says() {
        let (n, mu, a) = (10.0, 0.5, 0.03);
        let contacts = [
            Contact {
                point: [-a, 0.0],
                normal: [1.0, 0.0],
                mu,
                max_normal_force: n,
            },
            Contact {
                point: [a, 0.0],
                normal: [-1.0, 0.0],
                mu,
                max_normal_force: n,
            },
        ];
        let w = planar_wrenches(&contacts, [0.0, 0.0], 0.05);
        for weight in [0.0, 4.0, 8.0, 9.999] {
            let load = [0.0, -weight, 0.0];
            let along = |d: [f64; 3]| max_disturbance(&w, load, d).unwrap().unwrap();
            let x = n - weight / (2.0 * mu);
            assert!((along([1.0, 0.0, 0.0]) - x).abs() < 1e-9);
            assert!((along([-1.0, 0.0, 0.0]) - x).abs() < 1e-9);
            assert!((along([0.0, -1.0, 0.0]) - (2.0 * mu * n - weight)).abs() < 1e-9);
            assert!((along([0.0, 1.0, 0.0]) - (2.0 * mu * n + weight)).abs() < 1e-9);
        }
        // Too heavy: not held, even though a push upwards would help.
        assert!(!holds(&w, [0.0, -10.5, 0.0]).unwrap());
        assert_eq!(
            max_disturbance(&w, [0.0, -10.5, 0.0], [0.0, 1.0, 0.0]).unwrap(),
            None
        );
    }
}
