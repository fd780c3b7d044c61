//! The references' tables are tens of thousands of independent integrals: spread them
//! over the machine's cores (CI has two) with scoped threads, no thread pool.

/// `f(0..n)` in order, computed in contiguous chunks on every available core.
pub fn par_map<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get()).min(n.max(1));
    let chunk = n.div_ceil(threads.max(1)).max(1);
    let f = &f;
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..n)
            .step_by(chunk)
            .map(|start| s.spawn(move || (start..(start + chunk).min(n)).map(f).collect::<Vec<T>>()))
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("a reference worker panicked")).collect()
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn keeps_the_order_of_its_indices() {
        let v = super::par_map(1001, |i| i * 2);
        assert_eq!(v.len(), 1001);
        assert!(v.iter().enumerate().all(|(i, &x)| x == 2 * i));
        assert!(super::par_map(0, |i| i).is_empty());
    }
}
