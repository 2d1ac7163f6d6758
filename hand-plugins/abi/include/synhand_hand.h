/* synhand hand-plugin C ABI, version 1.
 *
 * A hand plugin is a shared library that exports two symbols:
 *
 *   uint32_t synhand_hand_abi_version(void);              // must return SYNHAND_HAND_ABI_VERSION
 *   const SynhandHandVTable *synhand_hand_plugin(void);   // a static table, never freed
 *
 * All data crossing the boundary is plain C: no C++ objects, no Rust trait objects. Strings
 * returned by the plugin must stay valid until destroy() is called on the handle. Functions return
 * 0 on success and a non-zero code on failure; they must never let an exception or a panic escape.
 * Units: radians, metres. Jacobians have 3*n_points rows by n_actuators columns, written through
 * the strides the host passes. name/count/actuator/joint/reference_point/reference_positions/
 * reference_jacobian may be called from several threads at once on one handle: keep them pure.
 */
#ifndef SYNHAND_HAND_H
#define SYNHAND_HAND_H
#include <stddef.h>
#include <stdint.h>

#define SYNHAND_HAND_ABI_VERSION 1u

enum SynhandJointKind { SYNHAND_REVOLUTE = 0, SYNHAND_CONTINUOUS = 1, SYNHAND_PRISMATIC = 2 };

typedef struct SynhandJoint {
    const char *name;
    uint32_t kind;         /* enum SynhandJointKind */
    double lower, upper;   /* limits; ignored for continuous joints */
    uint32_t actuator;     /* index of the actuator that drives the joint */
    double multiplier;     /* q_joint = multiplier * q_actuator + offset */
    double offset;
} SynhandJoint;

typedef struct SynhandActuator {
    const char *name;
    uint32_t kind;
} SynhandActuator;

typedef struct SynhandReferencePoint {
    const char *name;
    const char *link;
    double offset[3];
} SynhandReferencePoint;

typedef struct SynhandHandVTable {
    uint32_t abi_version;  /* SYNHAND_HAND_ABI_VERSION */
    uint32_t struct_size;  /* sizeof(SynhandHandVTable) */
    /* config_json: the [hand] section's `config` table as JSON (UTF-8, NUL-terminated).
       On failure return NULL and write a NUL-terminated message into err (err_len bytes). */
    void *(*create)(const char *config_json, char *err, size_t err_len);
    void (*destroy)(void *hand);
    const char *(*name)(void *hand);
    size_t (*n_actuators)(void *hand);
    size_t (*n_joints)(void *hand);
    size_t (*n_reference_points)(void *hand);
    int32_t (*actuator)(void *hand, size_t i, SynhandActuator *out);
    int32_t (*joint)(void *hand, size_t i, SynhandJoint *out);
    int32_t (*reference_point)(void *hand, size_t i, SynhandReferencePoint *out);
    /* out_xyz: 3 * n_reference_points doubles */
    int32_t (*reference_positions)(void *hand, const double *q_a, size_t n_a, double *out_xyz, size_t n_out);
    /* rows = 3 * n_reference_points, cols = n_actuators; element (r, c) goes to
       out[r * row_stride + c * col_stride] (strides in doubles, as the host's matrix has them) */
    int32_t (*reference_jacobian)(void *hand, const double *q_a, size_t n_a, double *out, size_t rows, size_t cols,
                                  ptrdiff_t row_stride, ptrdiff_t col_stride);
} SynhandHandVTable;

#endif
