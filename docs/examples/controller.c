/* A controller loop around the exported human_arm C package (docs/guide/c_controller.md).
 *
 * Every 1 ms tick: read the posture (here: a simulated stroke), compute the feed-forward
 * torque T = I* q'' + q'^T P* q' + gravity with human_arm_inverse_dynamics, and the impulse
 * the saw would deliver to a soft workpiece with human_arm_impulse. No heap, one scratch
 * array shared by both functions. Prints the peak impulse and the torque at the last tick. */

#include <math.h>
#include <stdio.h>

#include "human_arm.h"

int main(void) {
  static double work[HUMAN_ARM_WORK_MAX + 1];
  const double dt = 1e-3, direction[2] = {1.0, 0.0}, soft = 1.0 / 0.35;
  double q[3], qd[3], qdd[3], tau[3], impulse[1], mobility[1], peak = 0.0;
  int k, j;
  for (k = 0; k < 500; ++k) { /* 0.5 s: the elbow extends while the shoulder swings */
    double t = k * dt;
    q[0] = -0.9 + 0.2 * sin(2.0 * t);  qd[0] = 0.4 * cos(2.0 * t);  qdd[0] = -0.8 * sin(2.0 * t);
    q[1] = 1.6 - 0.3 * t;              qd[1] = -0.3;                qdd[1] = 0.0;
    q[2] = 0.0;                        qd[2] = 0.0;                 qdd[2] = 0.0;
    if (human_arm_inverse_dynamics(q, qd, qdd, tau, work) != 0) return 1;
    if (human_arm_impulse(q, direction, 0.6, 0.0, soft, impulse, mobility, work) != 0) return 1;
    if (impulse[0] > peak) peak = impulse[0];
  }
  printf("ticks %d, peak impulse %.4f N s\n", k, peak);
  printf("last torque");
  for (j = 0; j < 3; ++j) printf(" %.6f", tau[j]);
  printf(" N m\n");
  return 0;
}
