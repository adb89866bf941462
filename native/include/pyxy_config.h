/*
 * pyxy_config.h: every compile-time limit of the pyxy C kernel, in one place.
 *
 * Each limit is a macro that a build can override (-DPYXY_MAX_WIDTH=640, or
 * a header of your own included first). Memory is fixed by these limits: a
 * pyxy_state holds everything one frame needs, so nothing is allocated at
 * run time. sizeof(pyxy_state) for a given configuration is what the README's
 * "RAM per frame width" table reports.
 *
 * When a frame needs more than a limit allows, the kernel stops that frame
 * and returns an error (PYXY_E_RUNS, PYXY_E_BLOBS): results are exact or
 * absent, never silently different.
 */
#ifndef PYXY_CONFIG_H
#define PYXY_CONFIG_H

/* Widest region processed, in pixels (x1 - x0). Pixy's frame is 320 wide. */
#ifndef PYXY_MAX_WIDTH
#define PYXY_MAX_WIDTH 320
#endif

/*
 * Runs kept on one row. Kept runs are disjoint and at least min_run pixels
 * long, so a row has at most width / min_run of them: the default covers
 * min_run = 1 on any frame (a checkerboard). With min_run >= 2, half is enough.
 */
#ifndef PYXY_MAX_RUNS
#define PYXY_MAX_RUNS PYXY_MAX_WIDTH
#endif

/*
 * Blobs open at once. Only blobs that runs of the previous row or of the
 * current row belong to are open, so 2 * PYXY_MAX_RUNS never runs out.
 */
#ifndef PYXY_MAX_OPEN
#define PYXY_MAX_OPEN (2 * PYXY_MAX_RUNS)
#endif

/*
 * 1: blobs carry the pixel sums (sum_x, sum_y, sum_xx, sum_yy, sum_xy) that
 * give the centroid and second moments, 40 bytes per blob. 0: leave them
 * out; blocks (signature, box, area) are unchanged.
 */
#ifndef PYXY_MOMENTS
#define PYXY_MOMENTS 1
#endif

/*
 * Pixels classified per pass. 0 (the default, for microcontrollers): one
 * pixel at a time, straight from the row (the hue is computed only for a
 * pixel some box accepts on saturation and value). N > 0 (the host
 * library: N = 512): a row is classified N pixels at a time in separate
 * loops over small buffers on the stack (about 7 N bytes), levels, then
 * saturation and hue, then one loop per box, which a compiler vectorises.
 * The signatures are the same either way.
 */
#ifndef PYXY_ROW_CHUNK
#define PYXY_ROW_CHUNK 0
#endif

/* Unsigned type of slot numbers; must hold PYXY_MAX_OPEN. */
#ifndef PYXY_INDEX_T
#define PYXY_INDEX_T uint16_t
#endif
/* The largest value PYXY_INDEX_T holds (checked against PYXY_MAX_OPEN). */
#ifndef PYXY_INDEX_MAX
#define PYXY_INDEX_MAX 65535u
#endif

#endif /* PYXY_CONFIG_H */
