//! The iceoryx2 service type of every channel: iceoryx2's own inter-process service
//! (`ipc::Service`, the same shared memory, connections and files, so a tool built on
//! `ipc::Service` sees our services) with one part replaced, the process-local shared pointer
//! behind each port and sample.
//!
//! Why: `ipc::Service` wraps the bookkeeping of every loaned sample in an `Rc`
//! (`SampleMutUninit::new` → `ChunkMutSharedState::new` → `Rc::new`), one heap allocation per
//! message sent. [`PooledRc`] is the same single-threaded reference count, but its blocks come
//! back to a per-thread free list when the last reference goes, so after the first messages a
//! publish allocates nothing (`scripts/bench --only ipc_one_way` counts it).

use core::cell::{Cell, RefCell};
use core::fmt::Debug;
use core::marker::PhantomData;
use core::ops::Deref;
use core::ptr::NonNull;
use iceoryx2::prelude::ZeroCopySend;
use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_cal::arc_sync_policy::{ArcSyncPolicy, ArcSyncPolicyCreationError, LockGuard};
use iceoryx2_cal::shm_allocator::bump_allocator::BumpAllocator;
use iceoryx2_cal::shm_allocator::pool_allocator::PoolAllocator;
use iceoryx2_cal::*;
use std::alloc::Layout;

/// The channels' service: `ipc::Service` with [`PooledRc`] as its process-local shared
/// pointer.
#[derive(Debug, Clone)]
pub struct Ipc {}

impl iceoryx2::service::Service for Ipc {
    type StaticStorage = static_storage::recommended::Ipc;
    type ConfigSerializer = serialize::recommended::Recommended;
    type PersistentDynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::recommended::PersistentIpc<T>;
    type Bag = bag::recommended::Recommended;
    type DynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::recommended::Ipc<T>;
    type ServiceNameHasher = hash::recommended::Recommended;
    type SharedMemory = shared_memory::recommended::Ipc<PoolAllocator>;
    type ResizableSharedMemory = resizable_shared_memory::recommended::Ipc<PoolAllocator>;
    type Connection = zero_copy_connection::recommended::Ipc;
    type Event = event::recommended::Ipc;
    type Monitoring = monitoring::recommended::Ipc;
    type Reactor = reactor::recommended::Ipc;
    type ArcThreadSafetyPolicy<T: Send + Debug + Abandonable> = PooledRc<T>;
    type BlackboardMgmt<KeyType: Send + Sync + Debug + ZeroCopySend + 'static> =
        dynamic_storage::recommended::Ipc<KeyType>;
    type BlackboardPayload = shared_memory::recommended::Ipc<BumpAllocator>;
    type UniqueId = iceoryx2::unique_id_generator::unique_system_id::UniqueSystemId;
}

impl iceoryx2::service::internal::ServiceInternal<Ipc> for Ipc {}

/// Most free blocks kept per size: a pool never holds more than a burst of samples needs.
const MAX_FREE_PER_LAYOUT: usize = 256;

/// Free blocks of one layout.
struct FreeList {
    layout: Layout,
    blocks: Vec<NonNull<u8>>,
}

std::thread_local! {
    /// Free blocks of this thread, by layout (a handful of layouts: one per shared type).
    static FREE: RefCell<Vec<FreeList>> = const { RefCell::new(Vec::new()) };
}

/// A block of `layout`: a free one of this thread if there is one, else a new one.
fn take_block(layout: Layout) -> Option<NonNull<u8>> {
    let reused = FREE
        .try_with(|free| {
            let mut free = free.try_borrow_mut().ok()?;
            free.iter_mut()
                .find(|l| l.layout == layout)
                .and_then(|l| l.blocks.pop())
        })
        .ok()
        .flatten();
    if reused.is_some() {
        return reused;
    }
    // SAFETY: `layout` has a non-zero size (it holds the count).
    NonNull::new(unsafe { std::alloc::alloc(layout) })
}

/// Give `block` of `layout` back: to this thread's free list while it has room, else to the
/// allocator.
///
/// # Safety
/// `block` came from [`take_block`] with this `layout` and holds no live value.
unsafe fn give_block(block: NonNull<u8>, layout: Layout) {
    let kept = FREE
        .try_with(|free| {
            let Ok(mut free) = free.try_borrow_mut() else {
                return false;
            };
            if !free.iter().any(|l| l.layout == layout) {
                free.push(FreeList {
                    layout,
                    blocks: Vec::with_capacity(16),
                });
            }
            match free.iter_mut().find(|l| l.layout == layout) {
                Some(l) if l.blocks.len() < MAX_FREE_PER_LAYOUT => {
                    l.blocks.push(block);
                    true
                }
                _ => false,
            }
        })
        .unwrap_or(false);
    if !kept {
        // SAFETY: the caller guarantees the block was allocated with `layout`.
        unsafe { std::alloc::dealloc(block.as_ptr(), layout) };
    }
}

struct Shared<T> {
    count: Cell<usize>,
    value: T,
}

/// A single-threaded reference-counted pointer whose blocks are recycled per thread: what
/// `Rc` is to iceoryx2's `SingleThreaded` policy, without an allocation per new value once
/// the pool holds blocks of its size. Like `Rc` it is neither `Send` nor `Sync`.
///
/// ```
/// use cadence::channels::PooledRc;
/// use core::ptr::NonNull;
/// use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
/// use iceoryx2_cal::arc_sync_policy::ArcSyncPolicy;
///
/// #[derive(Debug)]
/// struct Port(u32);
/// impl Abandonable for Port {
///     unsafe fn abandon_in_place(_this: NonNull<Self>) {}
/// }
///
/// let a = PooledRc::new(Port(7)).unwrap();
/// let b = a.clone();
/// assert_eq!(a.lock().0, 7);
/// drop(a);
/// assert_eq!(b.lock().0, 7); // the value lives until its last pointer goes
/// ```
pub struct PooledRc<T> {
    ptr: NonNull<Shared<T>>,
    _owns: PhantomData<Shared<T>>,
}

impl<T> PooledRc<T> {
    fn shared(&self) -> &Shared<T> {
        // SAFETY: the block holds a live `Shared<T>` while any pointer to it exists.
        unsafe { self.ptr.as_ref() }
    }
}

impl<T: Debug> Debug for PooledRc<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("PooledRc")
            .field("count", &self.shared().count.get())
            .field("value", &self.shared().value)
            .finish()
    }
}

impl<T> Clone for PooledRc<T> {
    fn clone(&self) -> Self {
        let c = &self.shared().count;
        c.set(c.get() + 1);
        PooledRc {
            ptr: self.ptr,
            _owns: PhantomData,
        }
    }
}

impl<T> Drop for PooledRc<T> {
    fn drop(&mut self) {
        let c = &self.shared().count;
        let n = c.get() - 1;
        c.set(n);
        if n == 0 {
            // SAFETY: the last pointer: drop the value, then recycle its block.
            unsafe {
                core::ptr::drop_in_place(self.ptr.as_ptr());
                give_block(self.ptr.cast(), Layout::new::<Shared<T>>());
            }
        }
    }
}

impl<T: Abandonable> Abandonable for PooledRc<T> {
    unsafe fn abandon_in_place(this: NonNull<Self>) {
        // SAFETY: `this` points to a live pointer (the trait's contract).
        let me = unsafe { this.as_ref() };
        if me.shared().count.get() == 1 {
            // The only pointer: abandon the value in place and leak its block, as iceoryx2's
            // own policy does.
            // SAFETY: the value is live and nobody else refers to it.
            unsafe { T::abandon_in_place(NonNull::from(&me.shared().value)) };
        } else {
            // Another pointer keeps the value: only this one goes.
            // SAFETY: `this` is not used after abandonment (the trait's contract).
            unsafe { core::ptr::drop_in_place(this.as_ptr()) };
        }
    }
}

/// Access to the value of a [`PooledRc`] (single-threaded: nothing to lock).
pub struct PooledGuard<'parent, T> {
    value: &'parent T,
}

impl<T> Deref for PooledGuard<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.value
    }
}

impl<'parent, T: Send + Abandonable> LockGuard<'parent, T> for PooledGuard<'parent, T> {}

impl<T: Send + Debug + Abandonable> ArcSyncPolicy<T> for PooledRc<T> {
    type LockGuard<'parent>
        = PooledGuard<'parent, T>
    where
        Self: 'parent,
        T: 'parent;

    fn new(value: T) -> Result<Self, ArcSyncPolicyCreationError> {
        let Some(block) = take_block(Layout::new::<Shared<T>>()) else {
            return Err(ArcSyncPolicyCreationError::InsufficientResources);
        };
        let ptr = block.cast::<Shared<T>>();
        // SAFETY: the block is unused and sized and aligned for `Shared<T>`.
        unsafe {
            ptr.as_ptr().write(Shared {
                count: Cell::new(1),
                value,
            })
        };
        Ok(PooledRc {
            ptr,
            _owns: PhantomData,
        })
    }

    fn lock(&self) -> Self::LockGuard<'_> {
        PooledGuard {
            value: &self.shared().value,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};
    use std::sync::Arc;

    #[derive(Debug)]
    struct Tracked(Arc<AtomicU32>);
    impl Drop for Tracked {
        fn drop(&mut self) {
            self.0.fetch_add(1, Ordering::Relaxed);
        }
    }
    impl Abandonable for Tracked {
        unsafe fn abandon_in_place(_this: NonNull<Self>) {}
    }

    #[test]
    fn the_value_is_dropped_once_with_the_last_pointer_and_its_block_reused() {
        let drops = Arc::new(AtomicU32::new(0));
        let a = PooledRc::new(Tracked(drops.clone())).unwrap();
        let b = a.clone();
        let first = a.ptr.as_ptr() as usize;
        drop(a);
        assert_eq!(
            drops.load(Ordering::Relaxed),
            0,
            "a clone still holds the value"
        );
        drop(b);
        assert_eq!(drops.load(Ordering::Relaxed), 1);
        // the next value of that size takes the block back
        let c = PooledRc::new(Tracked(drops.clone())).unwrap();
        assert_eq!(c.ptr.as_ptr() as usize, first);
        drop(c);
        assert_eq!(drops.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn abandoning_the_only_pointer_skips_the_drop_and_a_shared_one_only_counts_down() {
        let drops = Arc::new(AtomicU32::new(0));
        let a = PooledRc::new(Tracked(drops.clone())).unwrap();
        let b = a.clone();
        b.abandon();
        assert_eq!(a.shared().count.get(), 1);
        a.abandon();
        assert_eq!(drops.load(Ordering::Relaxed), 0);
    }
}
