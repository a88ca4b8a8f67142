"""lgcf fixes the CPU-chosen numeric kernels before numpy loads, so a run's numbers do not depend on the CPU."""

import json
import os
import subprocess
import sys

from lgcf import PORTABLE_NUMERICS
from lgcf.numerics import numerics_report

REPORT = "import json, lgcf.numerics as n; print(json.dumps(n.numerics_report()))"


def report_in_child(code: str, **env) -> dict:
    base = {k: v for k, v in os.environ.items() if k not in PORTABLE_NUMERICS}
    out = subprocess.run([sys.executable, "-c", code], env={**base, **env}, capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.splitlines()[-1])


def test_this_session_computes_with_the_portable_kernels():
    """The golden runs and every figure the tests compare are computed with the kernels any CPU gets."""
    report = numerics_report()
    assert report["portable"], report
    assert report["blas_kernels"] == [PORTABLE_NUMERICS["OPENBLAS_CORETYPE"]] and not report["numpy_avx512"]


def test_importing_lgcf_first_fixes_the_kernels_and_a_set_variable_wins():
    assert report_in_child(REPORT)["portable"]
    chosen = report_in_child(REPORT, OPENBLAS_CORETYPE="Sandybridge")
    assert chosen["blas_kernels"] == ["Sandybridge"] and not chosen["portable"]


def test_numpy_loaded_before_lgcf_is_reported_as_the_cpus_choice():
    assert not report_in_child("import numpy\n" + REPORT)["portable"]
