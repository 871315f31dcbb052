//! The touch areas' bits: one per `touch.areas` link of the roles file, in state order.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::roles::MAX_TOUCH_AREAS;

/// Which touch areas are in contact, one bit per area of the roles file's `touch.areas` (any
/// count up to [`MAX_TOUCH_AREAS`]). `Copy`, so an arm step's report costs no allocation. Indexing
/// and [`Touch::iter`] read it like a `[bool]`; serialised as a list of booleans.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Touch {
    bits: u64,
    len: u8,
}

impl Touch {
    /// `len` areas, none touching.
    pub fn none(len: usize) -> Self {
        assert!(len <= MAX_TOUCH_AREAS, "{len} touch areas, at most {MAX_TOUCH_AREAS}");
        Touch {
            bits: 0,
            len: len as u8,
        }
    }

    /// From one boolean per area.
    pub fn from_bools(bools: &[bool]) -> Self {
        let mut t = Touch::none(bools.len());
        for (i, &b) in bools.iter().enumerate() {
            t.set(i, b);
        }
        t
    }

    /// The number of touch areas.
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// True for a hand without touch areas.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Area `i` touches something. Panics if `i` is not an area.
    pub fn get(&self, i: usize) -> bool {
        assert!(i < self.len(), "touch area {i} of {}", self.len);
        self.bits >> i & 1 == 1
    }

    /// Sets area `i`. Panics if `i` is not an area.
    pub fn set(&mut self, i: usize, on: bool) {
        assert!(i < self.len(), "touch area {i} of {}", self.len);
        if on {
            self.bits |= 1 << i;
        } else {
            self.bits &= !(1 << i);
        }
    }

    /// Some area touches something.
    pub fn any(&self) -> bool {
        self.bits != 0
    }

    /// The areas' bits in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = bool> + '_ {
        (0..self.len()).map(|i| self.get(i))
    }

    /// One boolean per area.
    pub fn to_vec(&self) -> Vec<bool> {
        self.iter().collect()
    }
}

impl std::ops::Index<usize> for Touch {
    type Output = bool;
    fn index(&self, i: usize) -> &bool {
        if self.get(i) { &true } else { &false }
    }
}

impl Serialize for Touch {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.iter())
    }
}

impl<'de> Deserialize<'de> for Touch {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<bool>::deserialize(d)?;
        if v.len() > MAX_TOUCH_AREAS {
            return Err(serde::de::Error::custom(format!(
                "{} touch areas, at most {MAX_TOUCH_AREAS}",
                v.len()
            )));
        }
        Ok(Touch::from_bools(&v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_round_trip_as_booleans() {
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        for len in [0usize, 1, 8, 63, 64] {
            for _ in 0..20 {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                let bools: Vec<bool> = (0..len).map(|i| rng >> (i % 64) & 1 == 1).collect();
                let t = Touch::from_bools(&bools);
                assert_eq!(t.len(), len);
                assert_eq!(t.to_vec(), bools);
                assert_eq!(t.any(), bools.iter().any(|&b| b));
                for (i, &b) in bools.iter().enumerate() {
                    assert_eq!(t[i], b);
                }
                let json = serde_json::to_string(&t).unwrap();
                assert_eq!(json, serde_json::to_string(&bools).unwrap());
                assert_eq!(serde_json::from_str::<Touch>(&json).unwrap(), t);
            }
        }
    }
}
