/* A C loop over an exported impulse function: the controller's view of impulsekit's C export.
 *
 * Built by bench/bench_c.py against the static library of an `impulsekit export-c` package:
 *   cc -O3 -std=c99 -DIK_HEADER='"human_arm.h"' -DIK_IMPULSE=human_arm_impulse -DIK_WORK=HUMAN_ARM_IMPULSE_WORK \
 *      -DIK_NQ=3 -DIK_TASK=2 \
 *      -I PKG impulse_loop.c PKG/libhuman_arm.a -lm
 * Usage: impulse_loop POSTURES.bin OUT.bin ROUNDS SPEED RESTITUTION INV_MASS N_1 .. N_TASK
 *   POSTURES.bin: K postures of IK_NQ doubles each (row after row); OUT.bin: the K impulses.
 * Prints one JSON object: the best and the median round, in ns per evaluation.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include IK_HEADER

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int main(int argc, char **argv) {
  FILE *f;
  long size, k, count;
  int r, rounds, i;
  double *q, *out, *times, n[IK_TASK], speed, e, inv_mass, mobility, t0;
  static double work[IK_WORK + 1]; /* the size the header asks for */
  if (argc != 7 + IK_TASK) {
    fprintf(stderr, "usage: %s POSTURES.bin OUT.bin ROUNDS SPEED RESTITUTION INV_MASS N_1..N_%d\n", argv[0], IK_TASK);
    return 2;
  }
  rounds = atoi(argv[3]);
  speed = atof(argv[4]);
  e = atof(argv[5]);
  inv_mass = atof(argv[6]);
  for (i = 0; i < IK_TASK; ++i) n[i] = atof(argv[7 + i]);
  f = fopen(argv[1], "rb");
  if (!f || fseek(f, 0, SEEK_END) != 0) return 3;
  size = ftell(f);
  rewind(f);
  count = size / (long)(sizeof(double) * IK_NQ);
  q = malloc(sizeof(double) * (size_t)(count * IK_NQ));
  out = malloc(sizeof(double) * (size_t)count);
  times = malloc(sizeof(double) * (size_t)(rounds > 0 ? rounds : 1));
  if (!q || !out || !times || rounds < 1 || count < 1) return 3;
  if (fread(q, sizeof(double), (size_t)(count * IK_NQ), f) != (size_t)(count * IK_NQ)) return 3;
  fclose(f);
  for (r = -3; r < rounds; ++r) { /* three warm-up rounds */
    t0 = now();
    for (k = 0; k < count; ++k) IK_IMPULSE(q + k * IK_NQ, n, speed, e, inv_mass, out + k, &mobility, work);
    if (r >= 0) times[r] = (now() - t0) / (double)count * 1e9;
  }
  f = fopen(argv[2], "wb");
  if (!f || fwrite(out, sizeof(double), (size_t)count, f) != (size_t)count) return 3;
  fclose(f);
  qsort(times, (size_t)rounds, sizeof(double), by_value);
  printf("{\"best_ns\": %.4f, \"median_ns\": %.4f, \"rounds\": %d, \"postures\": %ld}\n", times[0], times[rounds / 2], rounds, count);
  free(q);
  free(out);
  free(times);
  return 0;
}
