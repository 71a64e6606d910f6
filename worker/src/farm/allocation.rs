//! How many simulations this worker runs at once: the CPUs it was given, not the machine's.
//!
//! A batch system hands a job a share of a node; running one simulation per core of the whole
//! node would oversubscribe it. The order of trust: `--slots`, Slurm's allocation
//! (`SLURM_CPUS_PER_TASK`, then `SLURM_CPUS_ON_NODE`), the cgroup v2 CPU quota
//! (`/sys/fs/cgroup/cpu.max`, what Docker and Kubernetes set), then
//! `std::thread::available_parallelism` (affinity mask).

use std::fmt;

/// Where the slot count came from, for the start-up log line.
#[derive(Clone, Debug, PartialEq)]
pub enum AllocationSource {
    CommandLine,
    SlurmCpusPerTask,
    SlurmCpusOnNode,
    CgroupQuota {
        quota_us: u64,
        period_us: u64,
    },
    AvailableParallelism,
    /// Nothing could be read: one slot.
    Fallback,
}

impl fmt::Display for AllocationSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AllocationSource::CommandLine => write!(f, "--slots"),
            AllocationSource::SlurmCpusPerTask => write!(f, "SLURM_CPUS_PER_TASK"),
            AllocationSource::SlurmCpusOnNode => write!(f, "SLURM_CPUS_ON_NODE"),
            AllocationSource::CgroupQuota { quota_us, period_us } => {
                write!(f, "cgroup cpu.max quota {quota_us} us per {period_us} us")
            }
            AllocationSource::AvailableParallelism => write!(f, "available parallelism"),
            AllocationSource::Fallback => write!(f, "fallback (nothing detected)"),
        }
    }
}

/// The number of compute slots and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocation {
    pub slots: usize,
    pub source: AllocationSource,
}

/// What the environment says, gathered by the caller so that detection is a pure function.
#[derive(Clone, Debug, Default)]
pub struct AllocationInputs {
    pub slots_flag: Option<usize>,
    pub slurm_cpus_per_task: Option<String>,
    pub slurm_cpus_on_node: Option<String>,
    /// The contents of `/sys/fs/cgroup/cpu.max`, if readable.
    pub cgroup_cpu_max: Option<String>,
    pub available_parallelism: Option<usize>,
}

impl AllocationInputs {
    /// Reads this process's environment.
    pub fn from_environment(slots_flag: Option<usize>) -> Self {
        AllocationInputs {
            slots_flag,
            slurm_cpus_per_task: std::env::var("SLURM_CPUS_PER_TASK").ok(),
            slurm_cpus_on_node: std::env::var("SLURM_CPUS_ON_NODE").ok(),
            cgroup_cpu_max: std::fs::read_to_string("/sys/fs/cgroup/cpu.max").ok(),
            available_parallelism: std::thread::available_parallelism().ok().map(|n| n.get()),
        }
    }
}

/// The first source that gives a positive count wins. Malformed Slurm values are skipped (Slurm
/// writes plain integers; anything else is not Slurm's doing and should not size the pool).
pub fn detect_allocation(inputs: &AllocationInputs) -> Allocation {
    if let Some(slots) = inputs.slots_flag.filter(|&n| n > 0) {
        return Allocation { slots, source: AllocationSource::CommandLine };
    }
    if let Some(slots) = inputs.slurm_cpus_per_task.as_deref().and_then(positive_integer) {
        return Allocation { slots, source: AllocationSource::SlurmCpusPerTask };
    }
    if let Some(slots) = inputs.slurm_cpus_on_node.as_deref().and_then(positive_integer) {
        return Allocation { slots, source: AllocationSource::SlurmCpusOnNode };
    }
    if let Some((quota_us, period_us)) = inputs.cgroup_cpu_max.as_deref().and_then(cgroup_quota) {
        // A quota of 1.5 CPUs is two slots at 75 %: rounding up keeps the share busy.
        let slots = quota_us.div_ceil(period_us).max(1) as usize;
        return Allocation { slots, source: AllocationSource::CgroupQuota { quota_us, period_us } };
    }
    if let Some(slots) = inputs.available_parallelism.filter(|&n| n > 0) {
        return Allocation { slots, source: AllocationSource::AvailableParallelism };
    }
    Allocation { slots: 1, source: AllocationSource::Fallback }
}

fn positive_integer(text: &str) -> Option<usize> {
    text.trim().parse::<usize>().ok().filter(|&n| n > 0)
}

/// `cpu.max` is `"<quota> <period>"` in microseconds, or `"max <period>"` when unlimited.
fn cgroup_quota(text: &str) -> Option<(u64, u64)> {
    let mut fields = text.split_whitespace();
    let quota = fields.next()?.parse::<u64>().ok()?;
    let period = fields.next().map_or(Some(100_000), |p| p.parse::<u64>().ok())?;
    (quota > 0 && period > 0).then_some((quota, period))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> AllocationInputs {
        AllocationInputs { available_parallelism: Some(16), ..Default::default() }
    }

    #[test]
    fn the_flag_wins_over_everything() {
        let given = AllocationInputs {
            slots_flag: Some(3),
            slurm_cpus_per_task: Some("8".into()),
            cgroup_cpu_max: Some("200000 100000".into()),
            ..inputs()
        };
        assert_eq!(detect_allocation(&given), Allocation { slots: 3, source: AllocationSource::CommandLine });
    }

    #[test]
    fn slurm_cpus_per_task_before_cpus_on_node() {
        let given = AllocationInputs {
            slurm_cpus_per_task: Some("4\n".into()),
            slurm_cpus_on_node: Some("64".into()),
            ..inputs()
        };
        assert_eq!(detect_allocation(&given), Allocation { slots: 4, source: AllocationSource::SlurmCpusPerTask });
        let given = AllocationInputs { slurm_cpus_on_node: Some("12".into()), ..inputs() };
        assert_eq!(detect_allocation(&given), Allocation { slots: 12, source: AllocationSource::SlurmCpusOnNode });
    }

    #[test]
    fn malformed_slurm_values_fall_through() {
        let given = AllocationInputs {
            slurm_cpus_per_task: Some("four".into()),
            slurm_cpus_on_node: Some("0".into()),
            ..inputs()
        };
        assert_eq!(detect_allocation(&given).source, AllocationSource::AvailableParallelism);
    }

    #[test]
    fn a_cgroup_quota_is_rounded_up_to_whole_slots() {
        let given = AllocationInputs { cgroup_cpu_max: Some("150000 100000\n".into()), ..inputs() };
        let allocation = detect_allocation(&given);
        assert_eq!(allocation.slots, 2);
        assert_eq!(allocation.source, AllocationSource::CgroupQuota { quota_us: 150_000, period_us: 100_000 });
        let given = AllocationInputs { cgroup_cpu_max: Some("50000 100000".into()), ..inputs() };
        assert_eq!(detect_allocation(&given).slots, 1);
    }

    #[test]
    fn an_unlimited_cgroup_uses_the_available_parallelism() {
        let given = AllocationInputs { cgroup_cpu_max: Some("max 100000\n".into()), ..inputs() };
        assert_eq!(detect_allocation(&given), Allocation { slots: 16, source: AllocationSource::AvailableParallelism });
    }

    #[test]
    fn nothing_detected_is_one_slot() {
        let allocation = detect_allocation(&AllocationInputs::default());
        assert_eq!(allocation, Allocation { slots: 1, source: AllocationSource::Fallback });
    }
}
