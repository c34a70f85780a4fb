//! The solver's rayon pool of one instance, joined when the instance is freed.

/// The solver's rayon pool, whose threads have all exited when it is dropped.
///
/// A dropped `rayon::ThreadPool` ends its threads asynchronously. fmpy, like other
/// masters, unloads the FMU's library (`dlclose`) right after `FreeInstance`: a solver
/// thread still winding down then runs in unmapped code, or in a library loaded at the
/// same addresses later. So the pool's threads are spawned here, their handles kept,
/// and `drop` joins them after the pool (tested by counting the process's threads:
/// `test_no_thread_outlives_free_instance`).
pub struct JoinedPool {
    pool: Option<rayon::ThreadPool>,
    threads: std::sync::Arc<std::sync::Mutex<Vec<std::thread::JoinHandle<()>>>>,
}

impl JoinedPool {
    /// `threads` solver threads (0 = one per core).
    pub fn new(threads: usize) -> Result<JoinedPool, rayon::ThreadPoolBuildError> {
        let handles = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let kept = handles.clone();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("fdem-fmu-{i}"))
            .spawn_handler(move |thread| {
                let mut b = std::thread::Builder::new();
                if let Some(name) = thread.name() {
                    b = b.name(name.to_owned());
                }
                if let Some(size) = thread.stack_size() {
                    b = b.stack_size(size);
                }
                let h = b.spawn(|| thread.run())?;
                if let Ok(mut v) = kept.lock() {
                    v.push(h);
                }
                Ok(())
            })
            .build()?;
        Ok(JoinedPool {
            pool: Some(pool),
            threads: handles,
        })
    }

    /// Run `op` in the pool.
    pub fn install<R: Send>(&self, op: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(p) => p.install(op),
            None => op(),
        }
    }

    pub fn current_num_threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }
}

impl Drop for JoinedPool {
    fn drop(&mut self) {
        // ending the pool lets its threads leave their loops; then wait for each
        drop(self.pool.take());
        let handles = match self.threads.lock() {
            Ok(mut v) => std::mem::take(&mut *v),
            Err(_) => return,
        };
        for h in handles {
            let _ = h.join();
        }
    }
}
