//! The LUT cache: least recently used entries go first, bounded by the bytes the LUTs hold.
//! Keyed by camera id, the camera's version (a hash of its file) and the resolved view, so a
//! changed calibration never serves an old LUT.

use std::collections::{BTreeMap, HashMap};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use omniwarp::RemapLut;

/// A cache key: camera id, camera version, the view and projection as text.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Key {
    /// The camera id.
    pub camera: String,
    /// The camera's version.
    pub version: u64,
    /// The resolved view and projection (`Debug` text: equal views give equal keys).
    pub view: String,
}

#[derive(Debug)]
struct Entry {
    lut: Arc<RemapLut>,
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

/// An LRU cache of LUTs bounded in bytes.
#[derive(Debug)]
pub struct LutCache {
    capacity: usize,
    inner: Mutex<Inner>,
    /// Hit, miss and eviction counts.
    pub stats: CacheStats,
}

/// Bytes a LUT holds.
pub fn lut_bytes(lut: &RemapLut) -> usize {
    lut.map.len() * std::mem::size_of::<[f32; 2]>()
}

impl LutCache {
    /// An empty cache holding at most `capacity` bytes of LUTs (0 turns it off).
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

    /// The LUT of `key`, now the most recently used; counts a hit or a miss.
    pub fn get(&self, key: &Key) -> Option<Arc<RemapLut>> {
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
                Some(e.lut.clone())
            }
            None => {
                self.stats.misses.fetch_add(1, Ordering::Relaxed);
                None
            }
        }
    }

    /// Stores `lut` under `key`, dropping the least recently used entries to stay within the
    /// capacity; a LUT larger than the whole capacity is not kept.
    pub fn insert(&self, key: Key, lut: Arc<RemapLut>) {
        let bytes = lut_bytes(&lut);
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
        inner.map.insert(key, Entry { lut, bytes, tick });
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

    fn lut(n: u32) -> Arc<RemapLut> {
        Arc::new(RemapLut {
            width: n,
            height: 1,
            map: vec![[0.0, 0.0]; n as usize],
        })
    }

    fn key(camera: &str, view: &str) -> Key {
        Key {
            camera: camera.into(),
            version: 1,
            view: view.into(),
        }
    }

    #[test]
    fn lru_within_bytes() -> Result<(), String> {
        // Room for 3 LUTs of 10 pixels (80 bytes each).
        let cache = LutCache::new(240);
        for v in ["a", "b", "c"] {
            cache.insert(key("cam", v), lut(10));
        }
        // Touch "a": "b" is now the oldest and goes when "d" comes.
        cache.get(&key("cam", "a")).ok_or("a should be cached")?;
        cache.insert(key("cam", "d"), lut(10));
        if cache.get(&key("cam", "b")).is_some() {
            return Err("b, the least recently used, should have been evicted".into());
        }
        for v in ["a", "c", "d"] {
            cache
                .get(&key("cam", v))
                .ok_or(format!("{v} should still be cached"))?;
        }
        if cache.usage() != (3, 240) {
            return Err(format!("usage {:?}, expected (3, 240)", cache.usage()));
        }
        // Too large for the whole cache: not kept, nothing evicted.
        cache.insert(key("cam", "huge"), lut(31));
        if cache.usage() != (3, 240) {
            return Err(format!("usage {:?} after a too-large LUT", cache.usage()));
        }
        cache.insert(key("other", "a"), lut(5));
        cache.remove_camera("cam");
        if cache.usage() != (1, 40) {
            return Err(format!("usage {:?} after remove_camera", cache.usage()));
        }
        let s = &cache.stats;
        let (h, m, e) = (
            s.hits.load(Ordering::Relaxed),
            s.misses.load(Ordering::Relaxed),
            s.evictions.load(Ordering::Relaxed),
        );
        if (h, m, e) != (4, 1, 2) {
            return Err(format!("hits/misses/evictions {h}/{m}/{e}, expected 4/1/2"));
        }
        Ok(())
    }
}
