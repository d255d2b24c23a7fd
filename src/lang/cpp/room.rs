//! Room for a large text, made at once: the preprocessor's output (and
//! its own copy of a borrowed input) is written once from end to end.
//!
//! Fresh memory costs the system a fault for each page first written; a
//! text of a hundred megabytes is 25,000 pages of 4 KiB, and the faults
//! took a fifth of the preprocessor's time. On Linux the room is offered
//! for huge pages (2 MiB, `MADV_HUGEPAGE`), which the system uses when
//! it is set to on request; elsewhere, or when it declines, the room is
//! as any other.

/// Below this the pages are few: nothing to ask.
const WORTH_ASKING: usize = 8 << 20;

/// An empty text with room for `bytes`.
pub(super) fn with_room(bytes: usize) -> String {
    let text = String::with_capacity(bytes);
    offer_huge_pages(&text);
    text
}

/// Offers the room of `text` (its capacity, hence a `String`) for huge
/// pages, if it is large.
#[cfg(target_os = "linux")]
#[allow(clippy::ptr_arg)]
pub(super) fn offer_huge_pages(text: &String) {
    const PAGE: usize = 4096;
    let cap = text.capacity();
    if cap < WORTH_ASKING {
        return;
    }
    let start = text.as_ptr() as usize;
    let from = start.next_multiple_of(PAGE);
    let to = (start + cap) / PAGE * PAGE;
    // SAFETY: the range is whole pages of the text's own allocation;
    // the advice changes how they are backed, never what they hold. A
    // refusal (an old kernel, huge pages off) changes nothing.
    unsafe {
        libc::madvise(from as *mut libc::c_void, to - from, libc::MADV_HUGEPAGE);
    }
}

#[cfg(not(target_os = "linux"))]
#[allow(clippy::ptr_arg)]
pub(super) fn offer_huge_pages(_: &String) {}

#[cfg(test)]
mod tests {
    use super::*;

    /// Large and small, the room is there and the text empty.
    #[test]
    fn room_is_made() {
        for bytes in [0, 100, WORTH_ASKING, WORTH_ASKING + 12_345] {
            let mut t = with_room(bytes);
            assert!(t.is_empty() && t.capacity() >= bytes);
            t.push_str("abc");
            assert_eq!(t, "abc");
        }
    }
}
