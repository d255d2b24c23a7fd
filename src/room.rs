//! Room for a large text, made at once: a scene file read whole, the
//! preprocessor's output (and its own copy of a borrowed input), each
//! written once from end to end; and a frame's pixels, each written by
//! the thread that renders it.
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
pub(crate) fn with_room(bytes: usize) -> String {
    let text = String::with_capacity(bytes);
    offer_huge_pages(&text);
    text
}

/// No bytes yet, with room for `bytes`.
pub(crate) fn bytes_with_room(bytes: usize) -> Vec<u8> {
    let room = Vec::with_capacity(bytes);
    offer_room(room.as_ptr(), room.capacity());
    room
}

/// Offers the room of `text` (its capacity, hence a `String`) for huge
/// pages, if it is large.
#[allow(clippy::ptr_arg)]
pub(crate) fn offer_huge_pages(text: &String) {
    offer_room(text.as_ptr(), text.capacity());
}

/// Offers the memory of `items`, not yet touched, for huge pages, if it
/// is large. For a 512 x 512 frame's pixels, 2,048 faults of 4 KiB pages
/// were two thirds of the render's page faults.
pub(crate) fn offer_huge_pages_for<T>(items: &[T]) {
    offer_room(items.as_ptr().cast(), std::mem::size_of_val(items));
}

/// Offers the room of a vector or text, `cap` bytes from `start`, for
/// huge pages, if they are many.
#[cfg(target_os = "linux")]
fn offer_room(start: *const u8, cap: usize) {
    const PAGE: usize = 4096;
    if cap < WORTH_ASKING {
        return;
    }
    let start = start as usize;
    let from = start.next_multiple_of(PAGE);
    let to = (start + cap) / PAGE * PAGE;
    // SAFETY: the range is whole pages of the caller's own allocation;
    // the advice changes how they are backed, never what they hold. A
    // refusal (an old kernel, huge pages off) changes nothing.
    unsafe {
        libc::madvise(from as *mut libc::c_void, to - from, libc::MADV_HUGEPAGE);
    }
}

#[cfg(not(target_os = "linux"))]
fn offer_room(_: *const u8, _: usize) {}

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
            let mut b = bytes_with_room(bytes);
            assert!(b.is_empty() && b.capacity() >= bytes);
            b.extend_from_slice(b"abc");
            assert_eq!(b, b"abc");
        }
    }
}
