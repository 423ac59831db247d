"""Reading the kernel's preemption model, for the real-time driver's warning (osor_driver.realtime)."""

from __future__ import annotations

import pytest

from osor_driver.realtime import preemption_model

DYNAMIC = "#1 SMP PREEMPT_DYNAMIC Tue Dec 15 2026"
NONE_BUILD = "CONFIG_PREEMPT_BUILD=y\nCONFIG_PREEMPT_NONE=y\n# CONFIG_PREEMPT is not set\nCONFIG_PREEMPT_DYNAMIC=y\n"


@pytest.mark.parametrize(
    ("sched_preempt", "cmdline", "version", "config", "model"),
    [
        # debugfs names the active model, whatever the rest says
        ("none voluntary (full) lazy\n", "preempt=none", DYNAMIC, NONE_BUILD, "full"),
        (None, "quiet", "#1 SMP PREEMPT_RT Tue Dec 15 2026", None, "rt"),
        # a boot option chooses the model of a PREEMPT_DYNAMIC kernel ...
        (None, "console=ttyS0 preempt=voluntary quiet", DYNAMIC, NONE_BUILD, "voluntary"),
        # ... and without one the build's default holds (CONFIG_PREEMPT_BUILD is not CONFIG_PREEMPT)
        (None, "console=ttyS0 quiet", DYNAMIC, NONE_BUILD, "none"),
        (None, "", "#1 SMP PREEMPT", "CONFIG_PREEMPT_BUILD=y\nCONFIG_PREEMPT=y\n", "full"),
        # a boot option of a kernel that cannot switch changes nothing
        (None, "preempt=full", "#1 SMP", "CONFIG_PREEMPT_VOLUNTARY=y\n", "voluntary"),
        (None, "", "#1 SMP", None, None),
    ],
)
def test_the_preemption_model_comes_from_the_most_direct_source(sched_preempt, cmdline, version, config, model):
    assert preemption_model(sched_preempt, cmdline, version, config) == model
