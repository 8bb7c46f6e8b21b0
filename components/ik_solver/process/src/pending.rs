//! The twists waiting for their partner, by the contact sample they descend from: a map from
//! sequence number to message kept as a sorted vector whose capacity stays (a `BTreeMap` frees
//! its node when it empties and allocates one at the next insert: two heap calls per cycle).

/// Sorted by key, each key once.
#[derive(Debug)]
pub struct Pending<T> {
    items: Vec<(u64, T)>,
}

impl<T> Pending<T> {
    /// Room for `capacity` entries before the vector grows.
    pub fn with_capacity(capacity: usize) -> Self {
        Pending { items: Vec::with_capacity(capacity) }
    }

    /// Inserts or replaces the entry of `key`.
    pub fn insert(&mut self, key: u64, value: T) {
        match self.items.binary_search_by_key(&key, |(k, _)| *k) {
            Ok(i) => self.items[i].1 = value,
            Err(i) => self.items.insert(i, (key, value)),
        }
    }

    pub fn get(&self, key: u64) -> Option<&T> {
        self.items.binary_search_by_key(&key, |(k, _)| *k).ok().map(|i| &self.items[i].1)
    }

    /// The keys, newest (largest) first.
    pub fn keys_newest_first(&self) -> impl Iterator<Item = u64> + '_ {
        self.items.iter().rev().map(|(k, _)| *k)
    }

    /// Drops every entry at or below `key`.
    pub fn drop_through(&mut self, key: u64) {
        self.items.retain(|(k, _)| *k > key);
    }

    /// Drops the oldest entries beyond `n`.
    pub fn keep_newest(&mut self, n: usize) {
        let extra = self.items.len().saturating_sub(n);
        self.items.drain(..extra);
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    /// Against a BTreeMap driven by the same operations (the map it replaces).
    #[test]
    fn behaves_as_the_sorted_map_it_replaces() {
        let mut p = Pending::with_capacity(8);
        let mut m = BTreeMap::new();
        let mut x = 17u64;
        for step in 0..2000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let key = (x >> 33) % 40;
            match step % 5 {
                0..=2 => {
                    p.insert(key, step);
                    m.insert(key, step);
                }
                3 => {
                    p.drop_through(key);
                    m.retain(|k, _| *k > key);
                }
                _ => {
                    p.keep_newest(6);
                    while m.len() > 6 {
                        m.pop_first();
                    }
                }
            }
            assert_eq!(p.keys_newest_first().collect::<Vec<_>>(), m.keys().rev().copied().collect::<Vec<_>>());
            assert_eq!(p.get(key), m.get(&key));
            assert_eq!(p.len(), m.len());
        }
    }
}
