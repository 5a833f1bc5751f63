//! The plan cache: [`Undistorter`]s (one camera, one view, one projection, their LUT), least
//! recently used first out, bounded by the bytes their LUTs hold. Keyed by camera id, the
//! camera's version (a hash of its file), the resolved view and the projection, so a changed
//! calibration never serves an old LUT.
//!
//! The sampling options (interpolation, border, fill) are not in the key: they do not change
//! the LUT, and a plan runs with any of them ([`Undistorter::run_with`]). One plan per view
//! then serves every sampling, so the hit rate does not fall with each new `interp` or `fill`
//! and the bytes bound counts each LUT once.

use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use omniwarp::{Projection, Undistorter, View, ViewKind};

/// A cache key: what the LUT depends on, and nothing else.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Key {
    /// The camera id.
    pub camera: String,
    /// The camera's version.
    pub version: u64,
    /// The resolved view.
    pub view: ViewKey,
    /// How rays become fisheye pixels.
    pub projection: Projection,
}

impl Key {
    /// The key of `view` and `projection` for version `version` of camera `camera`.
    pub fn new(camera: &str, version: u64, view: &View, projection: Projection) -> Key {
        Key {
            camera: camera.to_string(),
            version,
            view: ViewKey::new(view),
            projection,
        }
    }
}

/// A resolved [`View`] as a hashable value: its kind, size and rotation with every `f64` as
/// its bits. Equal keys are bit-identical views, so they give bit-identical LUTs (two views
/// that differ only in, say, the sign of a zero are two entries: never a wrong hit).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ViewKey {
    kind: KindKey,
    width: u32,
    height: u32,
    /// The rotation's quaternion (x, y, z, w).
    rotation: [u64; 4],
}

/// [`ViewKind`] with its parameters as bits.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum KindKey {
    PerspectiveSf([u64; 1]),
    Pinhole([u64; 5]),
    Cylindrical([u64; 4]),
    Equirect([u64; 4]),
    Panoramic([u64; 2]),
    /// The target camera: its model and every parameter ([`omniwarp::Camera::named_params`];
    /// its size is the view's).
    Camera(omniwarp::ModelKind, Vec<u64>),
}

impl ViewKey {
    /// The key of `view`.
    pub fn new(view: &View) -> ViewKey {
        let b = f64::to_bits;
        let kind = match view.kind {
            ViewKind::PerspectiveSf { sf } => KindKey::PerspectiveSf([b(sf)]),
            ViewKind::Pinhole(k) => {
                KindKey::Pinhole([b(k.fx), b(k.fy), b(k.cx), b(k.cy), b(k.skew)])
            }
            ViewKind::Cylindrical { fx, fy, cx, cy } => {
                KindKey::Cylindrical([b(fx), b(fy), b(cx), b(cy)])
            }
            ViewKind::Equirect {
                lon_min,
                lon_max,
                lat_min,
                lat_max,
            } => KindKey::Equirect([b(lon_min), b(lon_max), b(lat_min), b(lat_max)]),
            ViewKind::Panoramic { rmin, rmax } => KindKey::Panoramic([b(rmin), b(rmax)]),
            ViewKind::Camera(ref c) => KindKey::Camera(
                c.kind(),
                c.named_params().into_iter().map(|(_, v)| b(v)).collect(),
            ),
        };
        let q = view.rotation.to_quat();
        ViewKey {
            kind,
            width: view.width,
            height: view.height,
            rotation: [b(q.x), b(q.y), b(q.z), b(q.w)],
        }
    }
}

#[derive(Debug)]
struct Entry {
    plan: Undistorter,
    bytes: usize,
    tick: u64,
}

#[derive(Debug, Default)]
struct Inner {
    map: HashMap<Key, Entry>,
    /// tick -> key, oldest first.
    order: BTreeMap<u64, Key>,
    bytes: usize,
    tick: u64,
}

/// Counters the metrics report.
#[derive(Debug, Default)]
pub struct CacheStats {
    /// Lookups that found their LUT.
    pub hits: AtomicU64,
    /// Lookups that did not.
    pub misses: AtomicU64,
    /// Entries dropped to make room.
    pub evictions: AtomicU64,
}

/// An LRU cache of plans bounded in the bytes of their LUTs.
#[derive(Debug)]
pub struct LutCache {
    capacity: usize,
    inner: Mutex<Inner>,
    /// Hit, miss and eviction counts.
    pub stats: CacheStats,
}

/// Bytes the LUT of `plan` holds: one `[f32; 2]` per output pixel (a
/// [`omniwarp::Strategy::CachedLut`] plan holds it from the start; a fused one once its
/// `lut()` is asked for, so it is counted as if it did).
pub fn plan_bytes(plan: &Undistorter) -> usize {
    let v = plan.view();
    (v.width as usize)
        .saturating_mul(v.height as usize)
        .saturating_mul(std::mem::size_of::<[f32; 2]>())
}

impl LutCache {
    /// An empty cache holding plans with at most `capacity` bytes of LUTs (0 turns it off).
    pub fn new(capacity: usize) -> Self {
        LutCache {
            capacity,
            inner: Mutex::new(Inner::default()),
            stats: CacheStats::default(),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        // Every update below leaves the maps consistent before it can panic.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The plan of `key` (a clone sharing the cached one), now the most recently used; counts
    /// a hit or a miss.
    pub fn get(&self, key: &Key) -> Option<Undistorter> {
        let mut g = self.lock();
        let inner = &mut *g;
        inner.tick += 1;
        let tick = inner.tick;
        match inner.map.get_mut(key) {
            Some(e) => {
                inner.order.remove(&e.tick);
                e.tick = tick;
                inner.order.insert(tick, key.clone());
                self.stats.hits.fetch_add(1, Ordering::Relaxed);
                Some(e.plan.clone())
            }
            None => {
                self.stats.misses.fetch_add(1, Ordering::Relaxed);
                None
            }
        }
    }

    /// Stores `plan` under `key`, dropping the least recently used entries to stay within the
    /// capacity; a plan whose LUT is larger than the whole capacity is not kept.
    pub fn insert(&self, key: Key, plan: Undistorter) {
        let bytes = plan_bytes(&plan);
        if bytes > self.capacity {
            return;
        }
        let mut g = self.lock();
        let inner = &mut *g;
        if let Some(old) = inner.map.remove(&key) {
            inner.order.remove(&old.tick);
            inner.bytes -= old.bytes;
        }
        while inner.bytes + bytes > self.capacity {
            let Some((_, oldest)) = inner.order.pop_first() else {
                break;
            };
            if let Some(e) = inner.map.remove(&oldest) {
                inner.bytes -= e.bytes;
                self.stats.evictions.fetch_add(1, Ordering::Relaxed);
            }
        }
        inner.tick += 1;
        let tick = inner.tick;
        inner.order.insert(tick, key.clone());
        inner.map.insert(key, Entry { plan, bytes, tick });
        inner.bytes += bytes;
    }

    /// Drops every entry of `camera` (after a PUT or DELETE).
    pub fn remove_camera(&self, camera: &str) {
        let mut g = self.lock();
        let inner = &mut *g;
        let keys: Vec<Key> = inner
            .map
            .keys()
            .filter(|k| k.camera == camera)
            .cloned()
            .collect();
        for k in keys {
            if let Some(e) = inner.map.remove(&k) {
                inner.order.remove(&e.tick);
                inner.bytes -= e.bytes;
            }
        }
    }

    /// (entries, bytes) held now.
    pub fn usage(&self) -> (usize, usize) {
        let g = self.lock();
        (g.map.len(), g.bytes)
    }

    /// The capacity in bytes.
    pub fn capacity(&self) -> usize {
        self.capacity
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use omniwarp::{Engine, SampleOptions, Strategy};

    type Res<T> = Result<T, Box<dyn std::error::Error>>;

    /// A view of `n` x 1 pixels, told apart by `sf`.
    fn view(sf: f64, n: u32) -> Res<View> {
        Ok(View::perspective_sf(sf, n, 1)?)
    }

    /// A plan of `view` (its LUT computed: `n` pixels, 8 bytes each).
    fn plan(view: View) -> Res<Undistorter> {
        let model = omniwarp::Camera::from(omniwarp::assets::sample_model().scaled(0.05, 80, 80)?);
        Ok(Undistorter::with_strategy(
            Engine::Native,
            model,
            view,
            Projection::Invpol,
            SampleOptions::default(),
            Strategy::CachedLut,
        )?)
    }

    fn key(camera: &str, view: &View) -> Key {
        Key::new(camera, 1, view, Projection::Invpol)
    }

    #[test]
    fn lru_within_bytes() -> Res<()> {
        // Room for 3 LUTs of 10 pixels (80 bytes each).
        let cache = LutCache::new(240);
        let [a, b, c, d] = [
            view(1.0, 10)?,
            view(2.0, 10)?,
            view(3.0, 10)?,
            view(4.0, 10)?,
        ];
        for v in [&a, &b, &c] {
            cache.insert(key("cam", v), plan(v.clone())?);
        }
        // Touch "a": "b" is now the oldest and goes when "d" comes.
        cache.get(&key("cam", &a)).ok_or("a should be cached")?;
        cache.insert(key("cam", &d), plan(d.clone())?);
        if cache.get(&key("cam", &b)).is_some() {
            return Err("b, the least recently used, should have been evicted".into());
        }
        for v in [a, c, d] {
            let p = cache
                .get(&key("cam", &v))
                .ok_or(format!("{v:?} should still be cached"))?;
            if *p.view() != v {
                return Err(format!("the plan of {v:?} is for {:?}", p.view()).into());
            }
        }
        if cache.usage() != (3, 240) {
            return Err(format!("usage {:?}, expected (3, 240)", cache.usage()).into());
        }
        // Too large for the whole cache: not kept, nothing evicted.
        let huge = view(5.0, 31)?;
        cache.insert(key("cam", &huge), plan(huge)?);
        if cache.usage() != (3, 240) {
            return Err(format!("usage {:?} after a too-large LUT", cache.usage()).into());
        }
        let small = view(1.0, 5)?;
        cache.insert(key("other", &small), plan(small)?);
        cache.remove_camera("cam");
        if cache.usage() != (1, 40) {
            return Err(format!("usage {:?} after remove_camera", cache.usage()).into());
        }
        let s = &cache.stats;
        let (h, m, e) = (
            s.hits.load(Ordering::Relaxed),
            s.misses.load(Ordering::Relaxed),
            s.evictions.load(Ordering::Relaxed),
        );
        if (h, m, e) != (4, 1, 2) {
            return Err(format!("hits/misses/evictions {h}/{m}/{e}, expected 4/1/2").into());
        }
        Ok(())
    }

    #[test]
    fn keys_separate_what_changes_the_lut() -> Res<()> {
        let v = view(4.0, 10)?;
        let base = key("cam", &v);
        if base != key("cam", &view(4.0, 10)?) {
            return Err("equal views should give equal keys".into());
        }
        let mut rotated = v.clone();
        rotated.rotation = omniwarp::view::rotation_from_ypr(0.1, 0.0, 0.0);
        let others = [
            ("camera", key("other", &v)),
            ("version", Key::new("cam", 2, &v, Projection::Invpol)),
            ("projection", Key::new("cam", 1, &v, Projection::Exact)),
            ("sf", key("cam", &view(4.5, 10)?)),
            ("size", key("cam", &view(4.0, 11)?)),
            ("rotation", key("cam", &rotated)),
            ("kind", key("cam", &View::cylindrical(1.0, None, 10, 1)?)),
        ];
        for (what, k) in others {
            if k == base {
                return Err(format!("another {what} should give another key").into());
            }
        }
        Ok(())
    }
}
