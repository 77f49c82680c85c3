//! Sparse contact memory between particles and walls.
//!
//! Only the few particles that touch a wall (or are held by a bridge to it) need a
//! history, a force and the other per-contact memory. Storing these densely, per
//! particle and wall, cost 57 B per particle and wall, almost all of it zeros. Here a
//! record exists only while a contact (or its memory) lasts.
//!
//! The records are grouped by the gather pass's chunks of particle slots and sorted by
//! `(slot, wall)` within a chunk. The gather pass walks a chunk's particles in slot
//! order with a cursor into the chunk's records and updates them in place. Records of
//! contacts that form wait in a second buffer, those of contacts that end are marked,
//! and only a chunk where either happened puts its list back in order at the end (no
//! allocation in the steady state). Each chunk owns its own buffers, so the chunks run
//! in parallel with no shared writes.
use crate::vec3::{Hist, V3};
use serde::{Deserialize, Serialize};

/// The memory of one particle's contact with one wall (64 B, and a box for the laws
/// with more state).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WallContact {
    /// The particle's slot ([`WallContact::GONE`] while a pass drops the record).
    pub slot: u32,
    /// The wall's index.
    pub wall: u32,
    /// Tangential history, as for pairs (`[0..3]` the spring, `[3]` the law's flag or
    /// maximum overlap).
    pub hist: Hist,
    /// Force on the particle from the wall at the last evaluation (N).
    pub force: V3,
    /// Rolling/twisting history and fractional memory, for the laws that have them
    /// (allocated at the first contact evaluation).
    pub extra: Option<Box<WallExtra>>,
}

impl WallContact {
    /// The slot of a record that a pass marked as ended.
    pub const GONE: u32 = u32::MAX;
}

/// The state of a wall contact that only some laws have.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WallExtra {
    /// Rolling/twisting history (zero without couples).
    pub roll: Hist,
    /// Overlap history of the fractional law (empty otherwise).
    pub frac: Vec<f64>,
}

/// The wall contacts of all particles, per chunk of `chunk` slots.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct WallContacts {
    /// Slots per chunk (the gather pass's chunk size).
    pub chunk: usize,
    /// Per chunk: its records, sorted by `(slot, wall)`.
    pub chunks: Vec<Vec<WallContact>>,
    /// Per chunk: the records of contacts formed during a gather pass, until they are
    /// merged at its end (scratch).
    #[serde(skip)]
    pub spare: Vec<Vec<WallContact>>,
}

impl WallContacts {
    /// An empty store for chunks of `chunk` slots.
    pub fn new(chunk: usize) -> Self {
        WallContacts {
            chunk,
            chunks: Vec::new(),
            spare: Vec::new(),
        }
    }

    /// Make room for `n` particles: one record buffer (and one spare) per chunk.
    pub fn resize(&mut self, n: usize) {
        let nc = n.div_ceil(self.chunk.max(1));
        self.chunks.resize_with(nc.max(self.chunks.len()), Vec::new);
        self.spare.resize_with(self.chunks.len(), Vec::new);
    }

    /// The record of particle `slot` with wall `wall`, if there is one.
    pub fn get(&self, slot: usize, wall: usize) -> Option<&WallContact> {
        let recs = self.chunks.get(slot / self.chunk.max(1))?;
        let key = (slot as u32, wall as u32);
        recs.binary_search_by_key(&key, |r| (r.slot, r.wall))
            .ok()
            .map(|k| &recs[k])
    }

    /// The force on particle `slot` from wall `wall` at the last evaluation (zero
    /// without a record).
    pub fn force(&self, slot: usize, wall: usize) -> V3 {
        self.get(slot, wall).map_or([0.0; 3], |r| r.force)
    }

    /// The tangential history of particle `slot` with wall `wall` (zero without a
    /// record).
    pub fn hist(&self, slot: usize, wall: usize) -> Hist {
        self.get(slot, wall).map_or([0.0; 4], |r| r.hist)
    }

    /// Records held.
    pub fn len(&self) -> usize {
        self.chunks.iter().map(Vec::len).sum()
    }

    /// True when no particle has a wall record.
    pub fn is_empty(&self) -> bool {
        self.chunks.iter().all(Vec::is_empty)
    }

    /// Follow a permutation of the particles (`perm[new] = old`, as
    /// `ParticleSet::permute`): every record moves to its particle's new slot and chunk.
    pub fn permute(&mut self, perm: &[usize]) {
        let mut inv = vec![0u32; perm.len()];
        for (new, &old) in perm.iter().enumerate() {
            inv[old] = new as u32;
        }
        let mut all: Vec<WallContact> = self.chunks.iter_mut().flat_map(std::mem::take).collect();
        for r in all.iter_mut() {
            r.slot = inv[r.slot as usize];
        }
        all.sort_unstable_by_key(|r| (r.slot, r.wall));
        self.resize(perm.len());
        for r in all {
            self.chunks[r.slot as usize / self.chunk].push(r);
        }
    }

    /// Bytes held, by capacity (records, their extra state and the spares).
    pub fn bytes(&self) -> usize {
        let rec = std::mem::size_of::<WallContact>();
        let vb = std::mem::size_of::<Vec<WallContact>>();
        let extra = |r: &WallContact| {
            r.extra.as_ref().map_or(0, |x| {
                std::mem::size_of::<WallExtra>() + x.frac.capacity() * std::mem::size_of::<f64>()
            })
        };
        let part = |v: &Vec<Vec<WallContact>>| {
            v.capacity() * vb
                + v.iter()
                    .map(|c| c.capacity() * rec + c.iter().map(extra).sum::<usize>())
                    .sum::<usize>()
        };
        part(&self.chunks) + part(&self.spare)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(slot: u32, wall: u32) -> WallContact {
        WallContact {
            slot,
            wall,
            force: [slot as f64, wall as f64, 1.0],
            ..Default::default()
        }
    }

    #[test]
    fn permute_moves_records_to_the_new_slots_in_order() {
        let mut w = WallContacts::new(2);
        w.resize(5);
        w.chunks[0] = vec![rec(0, 1), rec(1, 0)];
        w.chunks[2] = vec![rec(4, 0), rec(4, 2)];
        // new slot k holds old particle perm[k]
        let perm = [4, 3, 2, 1, 0];
        w.permute(&perm);
        assert_eq!(w.len(), 4);
        assert_eq!(w.get(0, 0).unwrap().force, [4.0, 0.0, 1.0]);
        assert_eq!(w.get(0, 2).unwrap().force, [4.0, 2.0, 1.0]);
        assert_eq!(w.get(3, 0).unwrap().force, [1.0, 0.0, 1.0]);
        assert_eq!(w.get(4, 1).unwrap().force, [0.0, 1.0, 1.0]);
        assert!(w.get(4, 0).is_none() && w.get(1, 0).is_none());
        assert_eq!(w.force(2, 0), [0.0; 3]);
        for c in &w.chunks {
            assert!(c
                .windows(2)
                .all(|p| (p[0].slot, p[0].wall) < (p[1].slot, p[1].wall)));
        }
        assert_eq!(w.chunks[1].len(), 1); // slot 3 of chunk 1 (slots 2 and 3)
    }
}
