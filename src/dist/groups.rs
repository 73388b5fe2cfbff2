//! Groups of ranks under MPI: past a few hundred ranks, rank 0 serves group leaders, each of
//! which serves its own group ([`super::relay`]), so that rank 0's messages grow with the
//! number of groups, not of ranks.
//!
//! The worker ranks 1..N are cut, in order, into groups of `size` ranks: the first rank of a
//! group leads it and renders nothing, the others render for it. A group of one rank (the
//! last, when `size` does not divide N) is a plain worker of rank 0. Every rank computes the
//! same layout from the world's size and the command line, so nothing is exchanged for it.

/// Groups switch on by themselves above this many worker ranks. The scaling model
/// (`docs/scaling.md`, *Hierarchy*) finds these groups (leaders that render nothing, pieces
/// cut four per rank) as efficient as one level only at 4096 workers, where they halve rank
/// 0's load, and less efficient from 512 to 2048 (at 1024 spp); below that, one level ...
pub const AUTO_ABOVE: usize = 4096;
/// ... with this many ranks each (a leader and 15 renderers).
pub const AUTO_SIZE: u32 = 16;

/// What one rank does.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Role {
    /// Rank 0.
    Server,
    /// Renders for `server`: rank 0, or its group's leader.
    Worker { server: u32 },
    /// Leads these ranks, for rank 0.
    Leader { members: Vec<u32> },
}

/// The layout of a job's ranks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Groups {
    ranks: u32,
    /// Ranks per group; 0 for none.
    size: u32,
}

/// A `--group-size` that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("--group-size {0}: use 0 (no groups) or 2 or more ranks (a leader and its workers)")]
pub struct BadGroupSize(pub u32);

impl Groups {
    /// The layout of `ranks` ranks (rank 0 included) with `--group-size` `requested`
    /// (`None`: groups of [`AUTO_SIZE`] above [`AUTO_ABOVE`] worker ranks, else none).
    pub fn new(ranks: usize, requested: Option<u32>) -> Result<Groups, BadGroupSize> {
        let size = match requested {
            Some(1) => return Err(BadGroupSize(1)),
            Some(g) => g,
            None if ranks.saturating_sub(1) > AUTO_ABOVE => AUTO_SIZE,
            None => 0,
        };
        Ok(Groups {
            ranks: ranks as u32,
            size,
        })
    }

    /// Ranks per group (0 for none).
    pub fn size(&self) -> u32 {
        self.size
    }

    /// Whether any rank leads a group.
    pub fn any(&self) -> bool {
        self.size >= 2 && self.ranks >= 3
    }

    /// The ranks of the group that `rank` (a worker rank) belongs to.
    fn group_of(&self, rank: u32) -> std::ops::Range<u32> {
        let first = 1 + (rank - 1) / self.size * self.size;
        first..(first + self.size).min(self.ranks)
    }

    /// What `rank` does.
    pub fn role(&self, rank: u32) -> Role {
        if rank == 0 {
            return Role::Server;
        }
        if !self.any() {
            return Role::Worker { server: 0 };
        }
        let g = self.group_of(rank);
        if g.len() < 2 {
            Role::Worker { server: 0 }
        } else if rank == g.start {
            Role::Leader {
                members: (g.start + 1..g.end).collect(),
            }
        } else {
            Role::Worker { server: g.start }
        }
    }

    /// The ranks rank 0 serves: the leaders and the workers of no group.
    pub fn top(&self) -> Vec<u32> {
        (1..self.ranks)
            .filter(|&r| !matches!(self.role(r), Role::Worker { server } if server != 0))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_worker_rank_has_one_server_and_leaders_serve_their_own() {
        for ranks in 1..40usize {
            for size in [None, Some(0), Some(2), Some(3), Some(16)] {
                let g = Groups::new(ranks, size).unwrap();
                let top = g.top();
                let mut served = vec![0u32; ranks];
                for r in 1..ranks as u32 {
                    match g.role(r) {
                        Role::Worker { server: 0 } => assert!(top.contains(&r)),
                        Role::Worker { server } => {
                            assert!(!top.contains(&r));
                            assert_eq!(
                                g.role(server),
                                Role::Leader {
                                    members: g.group_of(r).skip(1).collect()
                                }
                            );
                        }
                        Role::Leader { members } => {
                            assert!(top.contains(&r) && !members.is_empty());
                            for m in members {
                                served[m as usize] += 1;
                            }
                        }
                        Role::Server => panic!("rank {r}"),
                    }
                }
                for r in 1..ranks as u32 {
                    let led = matches!(g.role(r), Role::Worker { server } if server != 0);
                    assert_eq!(served[r as usize], u32::from(led), "{ranks} {size:?} {r}");
                }
            }
        }
    }

    #[test]
    fn groups_switch_on_above_the_threshold_and_one_is_refused() {
        assert!(!Groups::new(AUTO_ABOVE + 1, None).unwrap().any());
        let g = Groups::new(AUTO_ABOVE + 2, None).unwrap();
        assert!(g.any());
        assert_eq!(g.top().len(), (AUTO_ABOVE + 1).div_ceil(AUTO_SIZE as usize));
        assert!(!Groups::new(1000, Some(0)).unwrap().any());
        assert_eq!(Groups::new(8, Some(1)), Err(BadGroupSize(1)));
        // np 8 in groups of 3: leaders 1 and 4, rank 7 alone works for rank 0.
        let g = Groups::new(8, Some(3)).unwrap();
        assert_eq!(g.top(), vec![1, 4, 7]);
        assert_eq!(
            g.role(1),
            Role::Leader {
                members: vec![2, 3]
            }
        );
        assert_eq!(g.role(6), Role::Worker { server: 4 });
        assert_eq!(g.role(7), Role::Worker { server: 0 });
    }
}
