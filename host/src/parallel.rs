//! The one way the design spreads independent work over the cores: the
//! items in contiguous runs, one scoped thread per core, the results in the
//! items' order, so every figure is the same on any number of threads.

/// `f` of every item, in order, computed on up to 8 threads.
pub fn map_ordered<I: Sync, R: Send>(items: &[I], f: &(dyn Fn(&I) -> R + Sync)) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, 8);
    let chunk = items.len().div_ceil(threads).max(1);
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|part| scope.spawn(move || part.iter().map(f).collect::<Vec<R>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    })
}
