"""Peak resident memory of the running process (Linux), resettable so one phase's own peak can be read."""

from __future__ import annotations

import resource


def peak_rss_kib() -> int:
    """Peak RSS in KiB (VmHWM, which `reset_peak_rss` can reset)."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def reset_peak_rss() -> int:
    """Reset the peak RSS to the current RSS (Linux clear_refs 5); return it in KiB."""
    with open("/proc/self/clear_refs", "w") as clear:
        clear.write("5")
    return peak_rss_kib()
