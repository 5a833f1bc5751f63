//! Memory for the native engine's large outputs (images, LUTs): reserved without being
//! written, advised for transparent huge pages, and written band by band by the threads that
//! fill the bands: zeroed first only where the writer takes initialised memory (a LUT's
//! bands) or leaves bytes (an image under a Transparent border; `super::band`).
//!
//! Why: a fresh allocation of tens of MiB is new memory from the system, and its first write
//! faults once per 4 KiB page. On the 2-core VM this was measured on, touching a fresh 8K RGBA
//! image (133 MB) took about 100-130 ms in 4 KiB pages and 30-50 ms with huge pages
//! (`madvise(MADV_HUGEPAGE)`, which NumPy also applies to every array of 4 MiB or more), and
//! zeroing a reused 4K one (`vec![0; n]`) about 6 ms on one thread, a fifth of a remap.

use std::mem::MaybeUninit;

use bytemuck::Zeroable;

use crate::error::{Error, Result};

/// Sizes from which the huge-page advice is given (NumPy's threshold).
const HUGE_FROM: usize = 4 << 20;

/// Makes room in `v` for `len` elements in all (keeping its contents), without writing them:
/// an error naming `what` when the memory cannot be had. A large reservation is advised for
/// transparent huge pages (where the kernel has them; advice only, never an error).
pub(crate) fn reserve<T>(v: &mut Vec<T>, len: usize, what: &'static str) -> Result<()> {
    let more = len.saturating_sub(v.len());
    v.try_reserve_exact(more).map_err(|e| {
        Error::param(
            what,
            format!(
                "{len} elements of {} bytes could not be allocated: {e}",
                std::mem::size_of::<T>()
            ),
        )
    })?;
    let spare = v.spare_capacity_mut();
    advise_huge(spare.as_mut_ptr().cast(), std::mem::size_of_val(spare));
    Ok(())
}

/// Zeroes `band` and returns it as initialised elements.
pub(crate) fn zeroed<T: Zeroable>(band: &mut [MaybeUninit<T>]) -> &mut [T] {
    // SAFETY: all-zero bytes are a valid `T` (`Zeroable`); after `write_bytes` every element
    // is initialised, so the slice may be seen as `[T]` (same layout as `[MaybeUninit<T>]`).
    unsafe {
        std::ptr::write_bytes(band.as_mut_ptr(), 0, band.len());
        &mut *(band as *mut [MaybeUninit<T>] as *mut [T])
    }
}

#[cfg(target_os = "linux")]
fn advise_huge(ptr: *mut u8, len: usize) {
    const HUGE: usize = 2 << 20;
    if len < HUGE_FROM {
        return;
    }
    // The whole 2 MiB pages inside [ptr, ptr + len): the kernel maps huge pages only there.
    let start = (ptr as usize).next_multiple_of(HUGE);
    let end = (ptr as usize + len) / HUGE * HUGE;
    if end > start {
        // SAFETY: the range lies inside memory this process owns (the vector's spare
        // capacity); MADV_HUGEPAGE changes no contents, only how later faults are served.
        // The result is ignored: kernels without THP refuse the advice, which changes nothing.
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge(_ptr: *mut u8, _len: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reserve_keeps_contents_and_zeroed_initialises() -> Result<()> {
        let mut v = vec![7u32; 3];
        reserve(&mut v, 3 << 20, "test vector")?;
        assert!(v.capacity() >= 3 << 20);
        assert_eq!(v, [7, 7, 7]);
        let spare = &mut v.spare_capacity_mut()[..5];
        spare[0] = MaybeUninit::new(9);
        assert_eq!(zeroed(spare), [0; 5]);
        Ok(())
    }

    #[test]
    fn an_impossible_reservation_is_an_error_naming_it() {
        let mut v = Vec::<u64>::new();
        let e = reserve(&mut v, usize::MAX / 4, "huge LUT").unwrap_err();
        assert!(e.to_string().contains("huge LUT"), "{e}");
    }
}
