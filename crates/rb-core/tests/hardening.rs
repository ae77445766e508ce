//! The core never aborts on a request it cannot meet: allocations that fail are `Error::OutOfMemory`, and any
//! thread count asked of the sweeps' pool ends in a pool size within the machine's cores.

use proptest::prelude::*;
use rb_core::Error;
use rb_core::error::try_vec;
use rb_core::sweep::pool_size;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn any_thread_request_gives_a_pool_within_the_cores(text in "\\PC{0,12}|[0-9]{1,45}", available in 0usize..512) {
        let size = pool_size(Some(&text), available);
        prop_assert!((1..=available.max(1)).contains(&size.threads));
        let asked: Option<u128> = text.trim().parse().ok();
        match asked {
            Some(n) if n >= 1 && n <= available.max(1) as u128 => {
                prop_assert_eq!(size.threads as u128, n);
                prop_assert!(size.warning.is_none());
            }
            Some(0) => prop_assert!(size.warning.is_none()),
            _ if text.trim().is_empty() => prop_assert!(size.warning.is_none()),
            _ => prop_assert!(size.warning.unwrap().contains("RAYON_NUM_THREADS")),
        }
    }

    #[test]
    fn an_allocation_beyond_memory_is_an_error_naming_it(shift in 44u32..64) {
        let n = (1usize << shift) - 1;
        match try_vec::<f64>(n, "a test buffer") {
            Err(Error::OutOfMemory { what, bytes }) => {
                prop_assert_eq!(what, "a test buffer");
                prop_assert_eq!(bytes, n.saturating_mul(8));
            }
            Ok(_) => prop_assert!(false, "allocated {} bytes", n * 8),
            Err(e) => prop_assert!(false, "unexpected {:?}", e),
        }
    }
}

#[test]
fn a_small_allocation_succeeds_with_the_capacity_asked() {
    let v = try_vec::<f64>(1000, "a small buffer").unwrap();
    assert!(v.capacity() >= 1000 && v.is_empty());
}
