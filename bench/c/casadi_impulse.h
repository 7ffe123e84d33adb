/* A casadi-generated impulse function behind the exported impulse's C signature (bench/c/casadi_impulse.c),
 * so that bench/c/impulse_loop.c times the direct CasADi build exactly as it times impulsekit's export. */
#ifndef CASADI_IMPULSE_H
#define CASADI_IMPULSE_H
int casadi_impulse(const double *q, const double *direction, double speed, double restitution, double workpiece_inverse_mass,
                   double *impulse, double *mobility, double *work);
#endif
