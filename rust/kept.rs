//! Small per-thread caches of pure results (`kept`): the stroke's nodes of a collocation grid
//! (`collocation`) and the clustered time maps (`time_map`), which a map's row asks for again at
//! every γ. A kept value is what computing it again gives, to the bit, so results never
//! depend on which thread solved what before.

use std::cell::RefCell;
use std::thread::LocalKey;

/// A thread's kept (key, value) pairs, newest last.
pub(crate) type Kept<K, V> = RefCell<Vec<(K, V)>>;

/// The value kept for `key` in this thread's `cache`, or `make()`'s, then kept (with at most
/// `capacity` pairs, the oldest dropped first). `key` must hold every input of `make`.
pub(crate) fn kept<K: PartialEq, V: Clone>(
    cache: &'static LocalKey<Kept<K, V>>,
    capacity: usize,
    key: K,
    make: impl FnOnce() -> V,
) -> V {
    if let Some(v) = cache.with(|c| c.borrow().iter().find(|(k, _)| *k == key).map(|(_, v)| v.clone())) {
        return v;
    }
    let v = make(); // not borrowing the cache: `make` may keep values of its own
    cache.with(|c| {
        let mut c = c.borrow_mut();
        if c.len() >= capacity {
            c.remove(0);
        }
        c.push((key, v.clone()));
    });
    v
}

/// The value kept for `key` in this thread's `cache`, if any (nothing is kept anew).
pub(crate) fn peek<K: PartialEq, V: Clone>(cache: &'static LocalKey<Kept<K, V>>, key: &K) -> Option<V> {
    cache.with(|c| c.borrow().iter().find(|(k, _)| k == key).map(|(_, v)| v.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    thread_local! {
        static SQUARES: Kept<u64, u64> = const { RefCell::new(Vec::new()) };
    }

    #[test]
    fn keeps_the_last_values_and_makes_the_others() {
        let made = std::cell::Cell::new(0);
        let square = |x: u64| {
            kept(&SQUARES, 2, x, || {
                made.set(made.get() + 1);
                x * x
            })
        };
        assert_eq!((square(3), square(3), square(4)), (9, 9, 16));
        assert_eq!(made.get(), 2);
        assert_eq!(square(5), 25); // drops 3, the oldest
        assert_eq!((square(4), made.get()), (16, 3));
        assert_eq!((square(3), made.get()), (9, 4));
        SQUARES.with(|c| assert_eq!(c.borrow().len(), 2));
    }
}
