//! The ABI facts the header promises: `MpCore`'s size and alignment.

#[test]
fn mp_core_is_as_large_as_the_header_says_and_8_byte_aligned() {
    assert_eq!(
        core::mem::size_of::<mpcore::MpCore>(),
        mpcore::MP_CORE_WORDS * 8
    );
    assert_eq!(core::mem::align_of::<mpcore::MpCore>(), 8);
}
