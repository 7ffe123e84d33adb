"""The exported C of a parametric model takes p at run time, with the spec's values as a header constant.

Compiled with ``-std=c99 -pedantic -Wall -Wextra -Werror``, a driver calls the impulse with the
header's ``P_DEFAULT`` and with another p, against the casadi model loaded at those parameters.
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

import impulsekit as ik
from impulsekit.compiled import export_c
from impulsekit.modeling import derive
from impulsekit.modeling.spec import parse_spec
from tests.test_parameters import SPEC

STRICT = ["-O2", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]

DRIVER = """#include <stdio.h>
#include "par2.h"
int main(void) {
  static double work[PAR2_WORK_MAX + 1];
  const double q[2] = {0.4, 0.9}, n[2] = {1.0, 0.0};
  const double p_default[PAR2_N_PARAMETERS] = PAR2_P_DEFAULT, p_other[PAR2_N_PARAMETERS] = {0.41, 0.2};
  double f, mob;
  par2_impulse(q, n, 0.6, 0.0, 0.0, p_default, &f, &mob, work);
  printf("%.17g\\n", f);
  par2_impulse(q, n, 0.6, 0.0, 0.0, p_other, &f, &mob, work);
  printf("%.17g\\n", f);
  return 0;
}
"""


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_c_takes_p_at_run_time(tmp_path):
    folder = derive.derive(parse_spec(SPEC), tmp_path / "par2")
    pkg = export_c(folder, tmp_path / "c", functions=["impulse"])
    header = (pkg / "par2.h").read_text()
    assert "#define PAR2_N_PARAMETERS 2" in header and "#define PAR2_P_DEFAULT {0.33, 0.26}" in header
    (pkg / "driver.c").write_text(DRIVER)
    sources = [str(pkg / "par2.c"), str(pkg / "par2_impulse.c"), str(pkg / "driver.c")]
    subprocess.run(["cc", *STRICT, "-I", str(pkg), *sources, "-o", str(tmp_path / "driver"), "-lm"], check=True, capture_output=True)
    out = subprocess.run([str(tmp_path / "driver")], check=True, capture_output=True, text=True).stdout.split()
    q = np.array([0.4, 0.9])
    want = [ik.load(folder).impulse(q, direction=(1, 0), speed=0.6, workpiece_mass=np.inf),
            ik.load(folder, params={"upper": 0.41, "fore": 0.2}).impulse(q, direction=(1, 0), speed=0.6, workpiece_mass=np.inf)]
    np.testing.assert_allclose([float(v) for v in out], want, rtol=1e-13)
    assert abs(want[0] - want[1]) > 1e-3 * want[0]  # p changed the answer
