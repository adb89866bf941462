/*
 * pyxy.h: Pixy's colour-connected-components pipeline in portable C99.
 *
 * The same pipeline as the Python package pyxy, for microcontrollers and
 * for pyxy's "native" backend. Blobs and blocks are identical to Python's.
 *
 * Data flow, one row at a time (no frame buffer, mask or label image):
 *
 *   signature thresholds --pyxy_tables_add--> pyxy_tables (one box per signature, in slot order)
 *   row of RGB888/BGR888 pixels --pyxy_push_row--> per pixel: exact OpenCV
 *       HSV_FULL in integer arithmetic, signature = slot of the first box
 *       that holds (h, s, v), 0 if none
 *     --> runs (maximal stretches of one signature, >= min_run pixels)
 *     --> blobs (runs of one signature on adjacent rows sharing a column,
 *         4-connectivity; union-find over the open blobs of two rows)
 *     --> finished blobs with area >= min_area, into the caller's pyxy_blob array
 *   pyxy_end --> the blobs of the frame
 *   pyxy_select --> pyxy_block[]: area descending, then signature, top,
 *       left, first pixel; per-signature cap, max_blocks
 *   pyxy_pixy1_encode_frame / pyxy_pixy2_encode_blocks --> wire bytes
 *
 * Conventions (heatshrink, minmea): every public name starts with pyxy_ or
 * PYXY_; the caller owns every struct (nothing is allocated, there is no
 * global state, so separate states may run in separate threads); limits are
 * the macros of pyxy_config.h; functions return a pyxy_result, negative on
 * error. No floating point is used anywhere.
 */
#ifndef PYXY_H
#define PYXY_H

#include <stddef.h>
#include <stdint.h>

#include "pyxy_config.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PYXY_VERSION "0.1.0"
/*
 * The layout of the structs below (pyxy_config, pyxy_blob, pyxy_block,
 * pyxy_tables, pyxy_state's shape). Changed whenever one of them changes,
 * so a program or binding built against one header refuses a library built
 * from another (pyxy_check_build, PYXY_CHECK_BUILD).
 */
#define PYXY_ABI_VERSION 1u

/* What a function did. Errors are negative; PYXY_OK and PYXY_DROPPED are success. */
typedef enum pyxy_result {
    PYXY_OK = 0,
    PYXY_DROPPED = 1,       /* pyxy_end: the blob array filled up; the largest blobs were kept */
    PYXY_E_NULL = -1,       /* a required pointer is NULL */
    PYXY_E_ARGUMENT = -2,   /* a parameter is out of range (min_run 0, x0 >= x1, slot not 1..7, ...) */
    PYXY_E_WIDTH = -3,      /* x1 - x0 > PYXY_MAX_WIDTH */
    PYXY_E_HEIGHT = -4,     /* a row below y = 65535 (coordinates are 16-bit) */
    PYXY_E_RUNS = -5,       /* a row kept more than PYXY_MAX_RUNS runs; the frame is abandoned */
    PYXY_E_BLOBS = -6,      /* more than PYXY_MAX_OPEN blobs open; the frame is abandoned */
    PYXY_E_STATE = -7,      /* called out of order: push_row or end without begin */
    PYXY_E_BUFFER = -8,     /* an encoder's output buffer is too small */
    PYXY_E_BLOCK = -9,      /* a block the wire format cannot carry (signature 0, angle on a normal block) */
    PYXY_E_BUILD = -10      /* pyxy_check_build: the caller was built from another header or other PYXY_* limits */
} pyxy_result;

/* Channel order of the pixels in memory. */
typedef enum pyxy_channels { PYXY_RGB = 0, PYXY_BGR = 1 } pyxy_channels;

/* Pixy links: UART and I2C send 16-bit words low byte first, SPI high byte first. */
typedef enum pyxy_link { PYXY_LINK_UART = 0, PYXY_LINK_I2C = 1, PYXY_LINK_SPI = 2 } pyxy_link;

/* Signatures are numbered 1..PYXY_MAX_SIGNATURES, as on Pixy. */
#define PYXY_MAX_SIGNATURES 7
/* pyxy_select: no cap. */
#define PYXY_NO_LIMIT ((size_t)-1)
/* Most blocks in one Pixy2 getBlocks reply (14 bytes each in a 255-byte payload). */
#define PYXY_PIXY2_MAX_BLOCKS 18
/* Bytes of the longest getBlocks reply: 6 header bytes and 18 blocks. */
#define PYXY_PIXY2_MAX_REPLY (6 + 14 * PYXY_PIXY2_MAX_BLOCKS)

/* ------------------------------------------------------------------ colour */

/*
 * One signature's thresholds in OpenCV HSV_FULL levels (0..255 each),
 * inclusive. hue_min > hue_max wraps through 0 (red). These are Python's
 * Signature.effective_box(): the signature's range already applied.
 */
typedef struct pyxy_signature {
    uint8_t hue_min, hue_max;
    uint8_t sat_min, sat_max;
    uint8_t val_min, val_max;
} pyxy_signature;

/*
 * One signature as the classifier tests it: a pixel with levels (h, s, v)
 * is inside when, in 8-bit (mod 256) arithmetic,
 *     (uint8_t)(h - hue_min) <= hue_span, (uint8_t)(s - sat_min) <= sat_span
 *     and (uint8_t)(v - val_min) <= val_span.
 * hue_span = hue_max - hue_min mod 256 (an arc of the hue circle, wrapping
 * through 0 when hue_min > hue_max); sat_span and val_span are plain
 * interval widths. The rows of pyxy.color.signature_boxes(), byte for byte.
 */
typedef struct pyxy_box {
    uint8_t slot; /* the signature, 1..7 */
    uint8_t hue_min, hue_span;
    uint8_t sat_min, sat_span;
    uint8_t val_min, val_span;
} pyxy_box;

/*
 * The classification tables: the boxes of the enabled signatures, lowest
 * slot first (boxes[0..count)). A pixel's signature is the slot of the first
 * box that holds it, so the lowest slot wins an overlap: the lowest set bit
 * of Pixy's HClass[h] & SClass[s] & VClass[v]. 50 bytes.
 */
typedef struct pyxy_tables {
    uint8_t count; /* 0..PYXY_MAX_SIGNATURES */
    pyxy_box boxes[PYXY_MAX_SIGNATURES];
} pyxy_tables;

/* No boxes: no signature accepts anything. */
pyxy_result pyxy_tables_clear(pyxy_tables *tables);
/*
 * Set signature `slot` (1..7) to the thresholds `sig`: its box replaces the
 * slot's old one, in slot order. A signature with sat_min > sat_max or
 * val_min > val_max accepts nothing (the slot is left without a box).
 * PYXY_E_ARGUMENT for a slot outside 1..7 or tables that are not valid
 * (count above 7, slots not increasing).
 */
pyxy_result pyxy_tables_add(pyxy_tables *tables, unsigned slot, const pyxy_signature *sig);

/* Exact OpenCV 8-bit COLOR_RGB2HSV_FULL of one pixel: hsv[0] = H, hsv[1] = S, hsv[2] = V. */
void pyxy_hsv(uint8_t r, uint8_t g, uint8_t b, uint8_t hsv[3]);
/* The signature (0 for none) of a pixel whose bytes in memory are c0, c1, c2; 0 for invalid tables. */
unsigned pyxy_classify(const pyxy_tables *tables, pyxy_channels channels, uint8_t c0, uint8_t c1, uint8_t c2);
/* pyxy_hsv of n pixels (3 bytes each, in `channels` order) into out[3 * n]. */
pyxy_result pyxy_hsv_row(const uint8_t *pixels, size_t n, pyxy_channels channels, uint8_t *out);
/* pyxy_classify of n pixels into out[n]; PYXY_E_ARGUMENT for invalid tables. */
pyxy_result pyxy_classify_row(const pyxy_tables *tables, pyxy_channels channels, const uint8_t *pixels, size_t n,
                              uint8_t *out);

/* ------------------------------------------------------------------ blobs */

/*
 * A connected blob of one signature. Coordinates are pixels of the whole frame.
 *
 * Layout with PYXY_MOMENTS=1 (the host library), 64 bytes, aligned to 8:
 *     offset  0 int64_t  sum_x, 8 sum_y, 16 sum_xx, 24 sum_yy, 32 sum_xy
 *            40 uint32_t area, 44 first
 *            48 uint16_t left, 50 top, 52 right, 54 bottom, 56 signature
 *            58 int16_t  angle, then 4 bytes of padding
 * RAW_BLOB_DTYPE in src/pyxy/_kernels/blobs.py mirrors it, so the numba
 * kernel and this one write the same records; pyxy.native checks the size
 * and every offset (pyxy_sizeof_blob, pyxy_blob_offset) when it loads the
 * library. With PYXY_MOMENTS=0 the sums are left out (20 bytes).
 */
typedef struct pyxy_blob {
#if PYXY_MOMENTS
    /* Sums over the blob's pixels (x, y = column, row): centroid = sum_x / area, ... */
    int64_t sum_x, sum_y, sum_xx, sum_yy, sum_xy;
#endif
    uint32_t area;                    /* pixels */
    uint32_t first;                   /* y * frame_width + x of the first pixel in raster order */
    uint16_t left, top, right, bottom; /* bounding box, inclusive */
    uint16_t signature;               /* 1..7 (colour codes: their octal number) */
    int16_t angle;                    /* 0 from the kernel */
} pyxy_blob;

/* The fields of pyxy_blob in declaration order, for pyxy_blob_offset. */
typedef enum pyxy_blob_field {
    PYXY_FIELD_SUM_X = 0, PYXY_FIELD_SUM_Y, PYXY_FIELD_SUM_XX, PYXY_FIELD_SUM_YY, PYXY_FIELD_SUM_XY,
    PYXY_FIELD_AREA, PYXY_FIELD_FIRST, PYXY_FIELD_LEFT, PYXY_FIELD_TOP, PYXY_FIELD_RIGHT, PYXY_FIELD_BOTTOM,
    PYXY_FIELD_SIGNATURE, PYXY_FIELD_ANGLE, PYXY_BLOB_FIELDS
} pyxy_blob_field;

/* The fields of pyxy_config in declaration order, for pyxy_config_offset. */
typedef enum pyxy_config_field {
    PYXY_CONFIG_TABLES = 0, PYXY_CONFIG_MIN_AREA, PYXY_CONFIG_MIN_RUN, PYXY_CONFIG_FRAME_WIDTH, PYXY_CONFIG_X0,
    PYXY_CONFIG_X1, PYXY_CONFIG_Y0, PYXY_CONFIG_CHANNELS, PYXY_CONFIG_FIELDS
} pyxy_config_field;

/* What to find, and where. pyxy_config_default fills in Pixy's defaults. */
typedef struct pyxy_config {
    const pyxy_tables *tables; /* checked by pyxy_begin; must not change until pyxy_end */
    uint32_t min_area;     /* blobs with fewer pixels are not reported (Pixy's "Min block area"; default 20) */
    uint16_t min_run;      /* runs shorter than this are noise, dropped before assembly (>= 1; default 2) */
    uint16_t frame_width;  /* pixels per row of the frame, for the first-pixel raster index */
    uint16_t x0, x1;       /* the columns processed: x0 <= x < x1 <= frame_width */
    uint16_t y0;           /* the y of the first row */
    uint8_t channels;      /* pyxy_channels */
} pyxy_config;

/* One row's run: columns start..end of one signature, and the blob it belongs to. */
typedef struct pyxy_run {
    uint16_t start, end;
    PYXY_INDEX_T slot;
    uint8_t signature;
} pyxy_run;

/*
 * Everything one frame needs between calls; the caller owns it (static, on
 * the stack, or inside another struct) and never reads its fields.
 * sizeof(pyxy_state) is fixed by pyxy_config.h.
 */
typedef struct pyxy_state {
    pyxy_config config;
    pyxy_blob *out;        /* the caller's blob array */
    size_t capacity;       /* its length */
    size_t count;          /* blobs written */
    uint32_t dropped;      /* blobs that did not fit */
    uint32_t y;            /* the next row's y */
    int status;            /* 0 before begin or after end, 1 in a frame, or a pyxy_result error */
    uint16_t stamp;        /* changes every row; marks the blobs a row continued */
    uint16_t n_runs[2];
    uint16_t prev_pos;     /* first run of the previous row that a later run of this row can touch */
    uint16_t n_merged;
    uint16_t n_free;       /* slots in free_slots */
    uint16_t n_fresh;      /* slots never used in this frame: n_fresh .. PYXY_MAX_OPEN - 1 */
    uint8_t cur;           /* which of runs[] holds the current row */
    pyxy_run runs[2][PYXY_MAX_RUNS];
    pyxy_blob slots[PYXY_MAX_OPEN];
    PYXY_INDEX_T parent[PYXY_MAX_OPEN];
    uint16_t seen[PYXY_MAX_OPEN];
    PYXY_INDEX_T free_slots[PYXY_MAX_OPEN];
    PYXY_INDEX_T merged[PYXY_MAX_RUNS];
} pyxy_state;

/* Pixy's defaults: min_run 2, min_area 20, RGB, the whole width, y0 = 0. */
pyxy_result pyxy_config_default(pyxy_config *config, const pyxy_tables *tables, uint16_t width);

/*
 * Start a frame. Finished blobs with area >= min_area go to out[0..capacity).
 * When more blobs than that finish, the largest (in pyxy_select's order)
 * are kept and pyxy_end returns PYXY_DROPPED.
 */
pyxy_result pyxy_begin(pyxy_state *state, const pyxy_config *config, pyxy_blob *out, size_t capacity);
/* Process the next row: `row` points at its pixel 0; columns x0..x1-1 are read (3 bytes each). */
pyxy_result pyxy_push_row(pyxy_state *state, const uint8_t *row);
/* Finish the frame: the blobs still open are finished; *count = blobs in out. */
pyxy_result pyxy_end(pyxy_state *state, size_t *count);
/* Blobs the last frame could not keep (0 unless pyxy_end returned PYXY_DROPPED). */
uint32_t pyxy_dropped(const pyxy_state *state);

/*
 * A whole frame: pyxy_begin, pyxy_push_row for rows y0 .. y0 + rows - 1 of
 * `frame` (row y starts at frame + y * row_stride), pyxy_end.
 */
pyxy_result pyxy_find_blobs(pyxy_state *state, const pyxy_config *config, const uint8_t *frame, size_t row_stride,
                            unsigned rows, pyxy_blob *out, size_t capacity, size_t *count);

/* ------------------------------------------------------------------ blocks */

/* What Pixy reports per object. */
typedef struct pyxy_block {
    uint32_t area;
    uint16_t signature;
    uint16_t x, y;            /* box centre: left + width / 2, top + height / 2 */
    uint16_t width, height;
    int16_t angle;            /* degrees; 0 for normal blocks */
    uint8_t index, age;       /* Pixy2 tracking id and age; 0 from pyxy_select */
} pyxy_block;

/* The block of one blob (Pixy's field formulas). */
void pyxy_blob_block(const pyxy_blob *blob, pyxy_block *block);

/*
 * Python's selection: sort blobs[0..n) in place by area descending, then
 * signature, top, left, first pixel (a total order); take them in that order,
 * skipping a blob whose signature already has max_per_signature blocks
 * (PYXY_NO_LIMIT: no cap), until max_blocks blocks are in out. *count =
 * blocks written. Uses no memory beyond its arguments (heapsort).
 */
pyxy_result pyxy_select(pyxy_blob *blobs, size_t n, size_t max_per_signature, pyxy_block *out, size_t max_blocks,
                        size_t *count);

/* ------------------------------------------------------------------ wire */

/* Bytes pyxy_pixy1_encode_frame writes for these blocks (0 for none). */
size_t pyxy_pixy1_frame_size(const pyxy_block *blocks, size_t n);
/*
 * One Pixy 1 frame: a frame-start word, then each block (signatures 1..7:
 * 7 words, angle must be 0; larger: colour codes, 8 words with the angle),
 * each with its checksum. No blocks: nothing (*length = 0).
 */
pyxy_result pyxy_pixy1_encode_frame(const pyxy_block *blocks, size_t n, pyxy_link link, uint8_t *buf,
                                    size_t capacity, size_t *length);
/*
 * A Pixy2 getBlocks reply (type 0x21, checksummed "af c1" header) for a
 * request with `sigmap` (bit s-1: signature s; 0x80: colour codes) and
 * `max_blocks`: the blocks whose signature the sigmap selects, in order, at
 * most max_blocks and at most PYXY_PIXY2_MAX_BLOCKS of them. A buffer of
 * PYXY_PIXY2_MAX_REPLY bytes always suffices.
 */
pyxy_result pyxy_pixy2_encode_blocks(const pyxy_block *blocks, size_t n, uint8_t sigmap, uint8_t max_blocks,
                                     uint8_t *buf, size_t capacity, size_t *length);

/* ------------------------------------------------------------------ build */

/*
 * Whether the caller was built from the same header, with the same limits,
 * as this library: PYXY_OK, or PYXY_E_BUILD when the ABI version, the size
 * of pyxy_state (which PYXY_MAX_WIDTH, PYXY_MAX_RUNS, PYXY_MAX_OPEN and
 * PYXY_INDEX_T set), the size of pyxy_blob (PYXY_MOMENTS) or PYXY_MAX_WIDTH
 * differ. A program linked with a library built with other limits would
 * otherwise overrun its pyxy_state; call PYXY_CHECK_BUILD() once at start-up.
 */
pyxy_result pyxy_check_build(unsigned abi_version, size_t sizeof_state, size_t sizeof_blob, unsigned max_width);
#define PYXY_CHECK_BUILD() pyxy_check_build(PYXY_ABI_VERSION, sizeof(pyxy_state), sizeof(pyxy_blob), PYXY_MAX_WIDTH)
/* PYXY_ABI_VERSION of the header this library was built from. */
unsigned pyxy_abi_version(void);

/* sizeof the structs, for bindings that check their layout. */
size_t pyxy_sizeof_state(void);
size_t pyxy_sizeof_blob(void);
size_t pyxy_sizeof_block(void);
size_t pyxy_sizeof_tables(void);
size_t pyxy_sizeof_config(void);
/* offsetof(pyxy_blob, field); (size_t)-1 for a field this build leaves out (the sums without moments) or no field. */
size_t pyxy_blob_offset(unsigned field);
/* offsetof(pyxy_config, field) (a pyxy_config_field); (size_t)-1 for no such field. */
size_t pyxy_config_offset(unsigned field);
/* The limits this library was built with. */
unsigned pyxy_max_width(void);
unsigned pyxy_max_runs(void);
unsigned pyxy_max_open(void);

#ifdef __cplusplus
}
#endif

#endif /* PYXY_H */
