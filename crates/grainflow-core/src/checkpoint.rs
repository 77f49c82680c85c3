//! Checkpoints: the full engine state (particles in slot order, neighbour list with
//! contact history, walls, step, time, configuration) as bytes, for a bit-for-bit
//! restart.
use crate::error::{Error, Result};
use crate::sim::Engine;

/// Magic header of checkpoint byte strings.
/// Version 02: per-contact history of 4 slots, rolling and fractional histories.
/// Version 03: wall contacts stored sparsely (`wall_contacts::WallContacts`).
/// Version 04: the pair history's slot 3 apart (`NeighborList::hist_s`), kept only
/// where a law uses it.
/// Version 05: no per-pair `[R*, m*]` (computed per contact, `neighbor::reduced_pair`).
/// Version 06: no per-particle moments of inertia (`ParticleSet::inertia_factor`).
/// Version 07: local adds (`NeighborList::local_adds`: pairs within a block of rows
/// without a slot).
const MAGIC: &[u8; 8] = b"GFCKPT07";

impl Engine {
    /// Serialise the whole state.
    pub fn to_checkpoint(&self) -> Result<Vec<u8>> {
        let mut out = MAGIC.to_vec();
        bincode::serialize_into(&mut out, self).map_err(|e| Error::Checkpoint(e.to_string()))?;
        Ok(out)
    }

    /// Restore a state written by [`Engine::to_checkpoint`]; `threads` as in
    /// [`Engine::set_threads`].
    pub fn from_checkpoint(bytes: &[u8], threads: usize) -> Result<Engine> {
        if bytes.len() < 8 || bytes[..6] != MAGIC[..6] {
            return Err(Error::Checkpoint(
                "not a grainflow checkpoint (bad header)".into(),
            ));
        }
        if bytes[..8] != MAGIC[..] {
            // a checkpoint of another format version: name both
            return Err(Error::Checkpoint(format!(
                "checkpoint format {} cannot be read by this build, which reads format {} \
                 (the engine state's layout changed between them); rerun from the scenario",
                String::from_utf8_lossy(&bytes[6..8]),
                String::from_utf8_lossy(&MAGIC[6..8]),
            )));
        }
        let mut e: Engine =
            bincode::deserialize(&bytes[8..]).map_err(|e| Error::Checkpoint(e.to_string()))?;
        // not part of the state: from the configuration, as at construction
        e.prune_lists = e.config.prune_lists.unwrap_or(true);
        e.nlist.sync_derived();
        e.nlist.place_on_huge_pages(&e.particles);
        e.set_threads(threads)?;
        Ok(e)
    }
}
