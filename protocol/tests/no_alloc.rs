//! The 1 kHz path does not allocate: encoding into a caller's buffer and decoding
//! Uplink, Downlink and Heartbeat packets make no heap allocation. (Own test binary,
//! because it installs a counting global allocator.)

use protocol::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; only counts calls on the current thread.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCS.with(|c| c.get())
}

#[test]
fn hot_path_does_not_allocate() {
    let header = Header {
        sender: Sender::User1,
        session_id: 1,
        tick: 0,
        seq: 0,
        config_hash: 0xfeed,
    };
    let mut up = Packet::new(header, Message::Uplink(Uplink::default()));
    let mut down = Packet::new(
        Header {
            sender: Sender::Server,
            ..header
        },
        Message::Downlink(Downlink::default()),
    );
    let mut hb = Packet::new(header, Message::Heartbeat);
    let mut buf = [0u8; MAX_PACKET_LEN];
    let mut reused = Vec::with_capacity(MAX_PACKET_LEN);
    let mut window = protocol::auth::ReplayWindow::new();
    let expect = Expect {
        session_id: 1,
        config_hash: 0xfeed,
    };

    let before = allocations();
    for n in 0..2000u64 {
        for p in [&mut up, &mut down, &mut hb] {
            p.header.tick = n;
            p.header.seq = n;
        }
        if let Message::Uplink(u) = &mut up.message {
            u.x[0] = n as f64 * 1e-3;
        }
        for p in [&up, &down, &hb] {
            let len = encode_into(p, &mut buf).unwrap();
            let back = decode(&buf[..len]).unwrap();
            assert!(validate(&back.header, back.kind(), &expect).is_ok());
            assert_eq!(&back, p);
            encode_into_vec(p, &mut reused).unwrap();
            assert_eq!(&reused[..], &buf[..len]);
        }
        assert!(window.check_and_accept(n).is_ok());
    }
    assert_eq!(allocations() - before, 0, "allocations on the 1 kHz path");

    // The counter itself works.
    let before = allocations();
    let v = vec![1u8; 3];
    assert!(allocations() > before);
    drop(v);
}

#[test]
fn sealing_and_opening_do_not_allocate() {
    use protocol::auth::*;
    let secret = Secret::new(b"no-alloc".to_vec()).unwrap();
    let keys = secret.session_keys(&[1; 16], &[2; 16], 1, Slot::One);
    let mut window = ReplayWindow::new();
    let mut p = Packet::new(
        Header {
            sender: Sender::User1,
            session_id: 1,
            tick: 0,
            seq: 0,
            config_hash: 0xfeed,
        },
        Message::Uplink(Uplink::default()),
    );
    let mut buf = [0u8; MAX_PACKET_LEN + TAG_LEN];
    let before = allocations();
    for n in 0..2000u64 {
        p.header.seq = n;
        let len = encode_into(&p, &mut buf).unwrap();
        let len = seal(&keys.up, &mut buf, len).unwrap();
        window.check(n).unwrap();
        let body = open(&keys.up, &buf[..len]).unwrap();
        window.accept(n);
        assert_eq!(decode(body).unwrap(), p);
    }
    assert_eq!(allocations() - before, 0, "seal/open/window allocated");
}
