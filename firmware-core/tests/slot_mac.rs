//! The slot tag of a keyed core ([`UploadMac`]): finished from the upload's
//! running image tag at the commit, checked over the whole image at boot.
//! A slot whose tag fails (tampered image with its CRC fixed, or a slot
//! written under another key) is not loaded: the boot falls back to the
//! other valid slot, the older policy.

use core_fixtures::nor_flash::SimFlash;
use firmware_core::storage::{
    PolicySlots, PolicyStore, SlotAuth, SlotSeal, UploadMac, HEADER_LEN, MAGIC,
};
use protocol::crc::Crc32;
use protocol::secoc::{self, MacKey};

type Flash = SimFlash<4, 1024>;
const SLOT: u32 = 4096;
const HOST_KEY: secoc::Key = [7; 16];

/// What a secured node holds after the upload of `image` numbered `upload`
/// in `session` (`firmware_core::auth`): the image tag's CMAC over its
/// prefix and every chunk, not finished.
fn seal(key: &secoc::Key, session: u32, upload: u16, image: &[u8]) -> SlotSeal {
    let k = MacKey::new(key);
    let mut state = k.begin();
    k.feed(
        &mut state,
        &secoc::image_tag_prefix(session, upload, image.len() as u32),
    );
    for chunk in image.chunks(48) {
        k.feed(&mut state, chunk);
    }
    // The commit's image tag comes from the same state.
    let tag = secoc::image_tag(&k, session, upload, image);
    assert!(k.end_verify(state.clone(), &tag));
    SlotSeal {
        state,
        session,
        upload,
    }
}

fn image(seed: u8, len: usize) -> Vec<u8> {
    (0..len)
        .map(|i| (i as u8).wrapping_mul(31).wrapping_add(seed))
        .collect()
}

fn slots<'a>(
    flash: &'a mut Flash,
    key: &secoc::Key,
) -> PolicySlots<&'a mut Flash, Option<UploadMac>> {
    PolicySlots::new(flash, Some(UploadMac::new(key)), 0, SLOT).unwrap()
}

fn load(flash: &mut Flash, key: &secoc::Key) -> Option<(u32, Vec<u8>)> {
    let mut buf = vec![0u8; 4096];
    let found = slots(flash, key).load(&mut buf).unwrap();
    found.map(|(stored, len)| (stored.sequence, buf[..len].to_vec()))
}

/// Rewrites slot `slot`'s image byte `at` and fixes its CRC, as anyone
/// with access to the flash but without the key can.
fn tamper(flash: &mut Flash, slot: usize, at: usize) {
    let start = slot * SLOT as usize;
    let bytes = flash.bytes_mut();
    let word = |b: &[u8], o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    assert_eq!(word(bytes, start), MAGIC);
    let len = word(bytes, start + 8) as usize;
    bytes[start + HEADER_LEN + at] ^= 0x40;
    let mut crc = Crc32::new();
    crc.update(&bytes[start + 4..start + 12]);
    crc.update(&bytes[start + 16..start + 32]);
    crc.update(&bytes[start + HEADER_LEN..start + HEADER_LEN + len]);
    let crc = crc.finish();
    bytes[start + 12..start + 16].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn issue_15_a_sealed_slot_tag_is_the_one_the_boot_computes() {
    let auth = UploadMac::new(&HOST_KEY);
    for len in [0usize, 1, 15, 16, 17, 300, 4000] {
        let img = image(3, len);
        let sealed = auth
            .sealed_tag(&seal(&HOST_KEY, 0xA1B2_C3D4, 9, &img), 5)
            .unwrap();
        assert!(auth.verify(5, &img, &sealed), "length {len}");
        assert!(
            !auth.verify(6, &img, &sealed),
            "another sequence, length {len}"
        );
        // The session and upload travel in the tag; the MAC binds them.
        let mut moved = sealed;
        moved[12] ^= 1;
        assert!(!auth.verify(5, &img, &moved));
        // Without a seal, the store computes the same kind of tag itself.
        assert!(auth.verify(5, &img, &auth.tag(5, &img)));
    }
}

#[test]
fn issue_15_a_tampered_slot_falls_back_to_the_older_policy() {
    let mut flash = Flash::new(8, 1);
    let (old, new) = (image(1, 1200), image(2, 1300));
    {
        let mut s = slots(&mut flash, &HOST_KEY);
        let first = s
            .store_sealed(&old, Some(&seal(&HOST_KEY, 11, 1, &old)))
            .unwrap()
            .unwrap();
        let second = s
            .store_sealed(&new, Some(&seal(&HOST_KEY, 12, 2, &new)))
            .unwrap()
            .unwrap();
        assert_eq!((first.sequence, second.sequence), (1, 2));
    }
    assert_eq!(load(&mut flash, &HOST_KEY), Some((2, new.clone())));
    // The newest slot (slot 1) changed, its CRC made right: only the tag
    // notices, and the boot loads the older policy.
    tamper(&mut flash, 1, 700);
    assert_eq!(load(&mut flash, &HOST_KEY), Some((1, old.clone())));
    // The next commit (after a boot's load) goes into the refused slot,
    // never over the good one.
    let third = image(3, 900);
    let mut s = slots(&mut flash, &HOST_KEY);
    assert_eq!(s.load(&mut vec![0u8; 4096]).unwrap().unwrap().0.sequence, 1);
    let stored = s
        .store_sealed(&third, Some(&seal(&HOST_KEY, 13, 3, &third)))
        .unwrap()
        .unwrap();
    assert_eq!(stored.sequence, 2);
    assert_eq!(load(&mut flash, &HOST_KEY), Some((2, third)));
    assert_eq!(
        flash.bytes()[SLOT as usize + HEADER_LEN..][..900],
        image(3, 900)[..]
    );
    // Both slots tampered: nothing is loaded, rather than a forged policy.
    tamper(&mut flash, 0, 5);
    tamper(&mut flash, 1, 5);
    assert_eq!(load(&mut flash, &HOST_KEY), None);
}

#[test]
fn issue_15_a_slot_written_under_another_key_does_not_load() {
    let mut flash = Flash::new(8, 1);
    let ours = image(4, 800);
    slots(&mut flash, &HOST_KEY)
        .store_sealed(&ours, Some(&seal(&HOST_KEY, 1, 1, &ours)))
        .unwrap();
    // A rogue with flash access but another key writes the newer slot:
    // made on its own flash, its slot 1 (sequence 2) copied into ours.
    let rogue_key = [9u8; 16];
    let forged = image(5, 800);
    let mut rogue = Flash::new(8, 1);
    {
        let mut s = slots(&mut rogue, &rogue_key);
        s.store_sealed(&ours, Some(&seal(&rogue_key, 1, 1, &ours)))
            .unwrap();
        let stored = s
            .store_sealed(&forged, Some(&seal(&rogue_key, 1, 2, &forged)))
            .unwrap()
            .unwrap();
        assert_eq!(stored.sequence, 2);
    }
    let slot1 = SLOT as usize..2 * SLOT as usize;
    flash.bytes_mut()[slot1.clone()].copy_from_slice(&rogue.bytes()[slot1]);
    assert_eq!(load(&mut flash, &rogue_key), Some((2, forged)));
    assert_eq!(load(&mut flash, &HOST_KEY), Some((1, ours)));
}
