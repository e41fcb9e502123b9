//! Shards of a sweep: which points one process runs (`--shard K/N`, SLURM array tasks).

use std::fmt;

use super::SweepError;

/// A shard of a sweep: the points `i` with `i mod count == index` (`index` 0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether point number `i` (0-based, manifest order) belongs to this shard.
    pub fn contains(&self, i: usize) -> bool {
        i % self.count == self.index
    }

    /// Parses `K/N`, K 1-based: `--shard 1/2` and `--shard 2/2` together make the sweep.
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let bad = |reason: &str| SweepError::BadShard {
            text: text.to_string(),
            reason: reason.to_string(),
        };
        let (k, n) = text.split_once('/').ok_or_else(|| bad("no `/`"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a whole number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if n == 0 {
            return Err(bad("N must be at least 1"));
        }
        if k == 0 || k > n {
            return Err(bad(&format!("K must be in 1..={n} (K is 1-based)")));
        }
        Ok(Shard {
            index: k - 1,
            count: n,
        })
    }

    /// The shard of a SLURM array task: index `SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN`
    /// (MIN taken as 0 if unset), count `SLURM_ARRAY_TASK_COUNT` or `count` if given.
    /// `None` when `SLURM_ARRAY_TASK_ID` is unset. `var` reads an environment variable.
    pub fn from_slurm(
        var: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> Result<Option<Shard>, SweepError> {
        let Some(id) = var("SLURM_ARRAY_TASK_ID") else {
            return Ok(None);
        };
        let bad = |reason: String| SweepError::BadShard {
            text: format!("SLURM_ARRAY_TASK_ID={id}"),
            reason,
        };
        let num = |name: &str, v: &str| -> Result<usize, SweepError> {
            v.trim()
                .parse()
                .map_err(|_| bad(format!("{name} = `{v}` is not a whole number")))
        };
        let id_n = num("SLURM_ARRAY_TASK_ID", &id)?;
        let min = match var("SLURM_ARRAY_TASK_MIN") {
            Some(v) => num("SLURM_ARRAY_TASK_MIN", &v)?,
            None => 0,
        };
        let count = match count {
            Some(c) => c,
            None => match var("SLURM_ARRAY_TASK_COUNT") {
                Some(v) => num("SLURM_ARRAY_TASK_COUNT", &v)?,
                None => {
                    return Err(bad(
                        "SLURM_ARRAY_TASK_COUNT is unset: give --shard-count N".into()
                    ))
                }
            },
        };
        if count == 0 {
            return Err(bad("the shard count must be at least 1".into()));
        }
        let index = id_n
            .checked_sub(min)
            .filter(|i| *i < count)
            .ok_or_else(|| bad(format!("task {id_n} − min {min} is not in 0..{count}")))?;
        Ok(Some(Shard { index, count }))
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index + 1, self.count)
    }
}
