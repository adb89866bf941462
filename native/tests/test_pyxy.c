/*
 * test_pyxy.c: table-driven tests of the pyxy C kernel.
 *
 * The tables come from the Python pyxy (vectors.h, written by make_vectors.py;
 * pyxy_signatures.h, written by `pyxy export-c`): colours with their cv2 HSV,
 * the signature boxes, frames with the blob records the numba kernel finds
 * (field by field, in its order), the blocks Python's
 * selection reports and the bytes Python's codecs send. Each frame is run
 * whole and row by row, with a blob array too small for it, and (built with
 * small limits, see the Makefile) with limits it exceeds, which must give an
 * error rather than a different answer.
 *
 * Prints one line per failed check and ends with "N passed, N failed".
 */
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "pyxy_internal.h"
#include "pyxy_signatures.h"
#include "vectors.h"

static unsigned passed, failed;

#define CHECK(cond, ...)                                              \
    do {                                                              \
        if (cond) {                                                   \
            ++passed;                                                 \
        } else {                                                      \
            ++failed;                                                 \
            printf("%s:%d: check failed: %s: ", __FILE__, __LINE__, #cond); \
            printf(__VA_ARGS__);                                      \
            printf("\n");                                             \
        }                                                             \
    } while (0)

#define COUNT(array) (sizeof(array) / sizeof((array)[0]))
/* Every COLOUR_STEP-th of the 2^24 colours is classified (the sanitized build: 7, as it is slow). */
#ifndef COLOUR_STEP
#define COLOUR_STEP 1
#endif
#define MAX_BLOBS 400

static pyxy_state state; /* static: it is large with the host's limits */
static pyxy_blob blobs[MAX_BLOBS];
static pyxy_blob copy[MAX_BLOBS];
static pyxy_block blocks[MAX_BLOBS];
static uint8_t wire[2048];

/* ------------------------------------------------------------------ colour */

static void test_division_tables(void)
{
    uint32_t i;
    CHECK(pyxy_s_div[0] == 0 && pyxy_h_div[0] == 0, "tables at 0");
    for (i = 1; i < 256; ++i) {
        /* round(a / b) = (2a + b) / 2b; no entry is a tie */
        CHECK(pyxy_s_div[i] == (int32_t)((2u * 255u * 4096u + i) / (2u * i)), "S_DIV[%u] = %ld", (unsigned)i,
              (long)pyxy_s_div[i]);
        CHECK(pyxy_h_div[i] == (int32_t)((2u * 256u * 4096u + 6u * i) / (12u * i)), "H_DIV[%u] = %ld", (unsigned)i,
              (long)pyxy_h_div[i]);
    }
}

static void test_hsv(void)
{
    size_t i;
    for (i = 0; i < COUNT(HSV_CASES); ++i) {
        const uint8_t *c = HSV_CASES[i];
        uint8_t hsv[3], bgr[3], row[3];
        pyxy_hsv(c[0], c[1], c[2], hsv);
        CHECK(hsv[0] == c[3] && hsv[1] == c[4] && hsv[2] == c[5], "rgb (%u, %u, %u): got hsv (%u, %u, %u), cv2 (%u, %u, %u)",
              c[0], c[1], c[2], hsv[0], hsv[1], hsv[2], c[3], c[4], c[5]);
        bgr[0] = c[2];
        bgr[1] = c[1];
        bgr[2] = c[0];
        CHECK(pyxy_hsv_row(bgr, 1, PYXY_BGR, row) == PYXY_OK && memcmp(row, c + 3, 3) == 0, "bgr case %u",
              (unsigned)i);
    }
    CHECK(pyxy_hsv_row(NULL, 1, PYXY_RGB, wire) == PYXY_E_NULL, "NULL pixels");
    CHECK(pyxy_hsv_row(NULL, 0, PYXY_RGB, NULL) == PYXY_OK, "no pixels");
}

/* The lowest slot of sigs[1..7] (used[slot] set) whose thresholds hold hsv, written from the thresholds. */
static unsigned by_thresholds(const pyxy_signature *sigs, const int *used, const uint8_t hsv[3])
{
    unsigned slot;
    for (slot = 1; slot <= PYXY_MAX_SIGNATURES; ++slot) {
        const pyxy_signature *t = &sigs[slot - 1];
        const int in_hue = t->hue_min <= t->hue_max ? hsv[0] >= t->hue_min && hsv[0] <= t->hue_max
                                                    : hsv[0] >= t->hue_min || hsv[0] <= t->hue_max;
        if (used[slot] && in_hue && hsv[1] >= t->sat_min && hsv[1] <= t->sat_max && hsv[2] >= t->val_min &&
            hsv[2] <= t->val_max) {
            return slot;
        }
    }
    return 0;
}

/*
 * Every colour (every COLOUR_STEP-th): pyxy_classify, one pixel at a time,
 * and pyxy_classify_row (chunks when PYXY_ROW_CHUNK > 0) give the slot the thresholds give.
 */
static void test_every_colour(const pyxy_tables *tables, const pyxy_signature *sigs, const int *used,
                              const char *what)
{
    const uint32_t step = COLOUR_STEP;
    static uint8_t pixels[3 * 4096], classes[4096];
    uint32_t c = 0, bad = 0, n;
    unsigned i;
    while (c < (1u << 24)) {
        for (n = 0; n < 4096 && c < (1u << 24); ++n, c += step) {
            pixels[3 * n] = (uint8_t)(c >> 16);
            pixels[3 * n + 1] = (uint8_t)(c >> 8);
            pixels[3 * n + 2] = (uint8_t)c;
        }
        if (pyxy_classify_row(tables, PYXY_RGB, pixels, n, classes) != PYXY_OK) {
            ++bad;
            break;
        }
        for (i = 0; i < n; ++i) {
            uint8_t hsv[3];
            const unsigned expect = (pyxy_hsv(pixels[3 * i], pixels[3 * i + 1], pixels[3 * i + 2], hsv),
                                     by_thresholds(sigs, used, hsv));
            bad += classes[i] != expect;
            bad += pyxy_classify(tables, PYXY_RGB, pixels[3 * i], pixels[3 * i + 1], pixels[3 * i + 2]) != expect;
            /* the same pixel in BGR order */
            bad += pyxy_classify(tables, PYXY_BGR, pixels[3 * i + 2], pixels[3 * i + 1], pixels[3 * i]) != expect;
        }
    }
    CHECK(bad == 0, "%s: %u colours classified unlike their thresholds", what, (unsigned)bad);
}

static void test_tables(void)
{
    static const pyxy_signature any = {0, 255, 0, 255, 0, 255};
    static const pyxy_signature wrap = {250, 5, 10, 200, 20, 240};
    static const pyxy_signature no_saturation = {0, 255, 9, 8, 0, 255};
    pyxy_signature sigs[PYXY_MAX_SIGNATURES];
    int used[PYXY_MAX_SIGNATURES + 1] = {0};
    pyxy_tables tables, bad;
    unsigned slot;
    CHECK(pyxy_tables_clear(&tables) == PYXY_OK && tables.count == 0, "clear");
    for (slot = 1; slot <= PYXY_MAX_SIGNATURES; ++slot) {
        if (PYXY_SIGNATURE_MASK & (1u << (slot - 1))) {
            CHECK(pyxy_tables_add(&tables, slot, &PYXY_SIGNATURES[slot - 1]) == PYXY_OK, "add slot %u", slot);
            used[slot] = 1;
        }
    }
    /* pyxy_tables_add on the exported thresholds gives the exported (Python) boxes, byte for byte */
    CHECK(memcmp(&tables, &PYXY_SIGNATURE_TABLES, sizeof tables) == 0, "tables differ from pyxy export-c's");
    CHECK(sizeof(pyxy_box) == 7 && sizeof(pyxy_tables) == 1 + 7 * PYXY_MAX_SIGNATURES, "box layout");
    test_every_colour(&tables, PYXY_SIGNATURES, used, "sigs.json");

    /* argument errors; invalid tables are refused, never read past their boxes */
    CHECK(pyxy_tables_add(&tables, 0, &any) == PYXY_E_ARGUMENT, "slot 0");
    CHECK(pyxy_tables_add(&tables, 8, &any) == PYXY_E_ARGUMENT, "slot 8");
    CHECK(pyxy_tables_add(NULL, 1, &any) == PYXY_E_NULL, "NULL tables");
    CHECK(pyxy_tables_add(&tables, 1, NULL) == PYXY_E_NULL, "NULL signature");
    CHECK(pyxy_tables_clear(NULL) == PYXY_E_NULL, "clear NULL");
    bad = tables;
    bad.count = PYXY_MAX_SIGNATURES + 1;
    CHECK(pyxy_tables_add(&bad, 1, &any) == PYXY_E_ARGUMENT, "count 8");
    CHECK(pyxy_classify_row(&bad, PYXY_RGB, wire, 1, wire + 3) == PYXY_E_ARGUMENT, "classify_row count 8");
    CHECK(pyxy_classify(&bad, PYXY_RGB, 10, 20, 30) == 0, "classify count 8");
    bad = tables;
    bad.boxes[1].slot = bad.boxes[0].slot;
    CHECK(pyxy_tables_add(&bad, 1, &any) == PYXY_E_ARGUMENT, "slots not increasing");
    bad.boxes[1].slot = 0;
    CHECK(pyxy_classify_row(&bad, PYXY_RGB, wire, 1, wire + 3) == PYXY_E_ARGUMENT, "slot 0 in the tables");
    CHECK(pyxy_classify_row(&tables, (pyxy_channels)2, wire, 1, wire + 3) == PYXY_E_ARGUMENT, "channels 2");
    CHECK(pyxy_classify_row(&tables, PYXY_RGB, NULL, 1, wire) == PYXY_E_NULL, "classify_row NULL");
    CHECK(pyxy_classify_row(&tables, PYXY_RGB, NULL, 0, NULL) == PYXY_OK, "classify_row nothing");

    /* boxes stay in slot order whatever order they are added in; adding a slot again replaces its box */
    pyxy_tables_clear(&tables);
    pyxy_tables_add(&tables, 5, &wrap);
    pyxy_tables_add(&tables, 2, &any);
    pyxy_tables_add(&tables, 7, &any);
    pyxy_tables_add(&tables, 2, &wrap);
    CHECK(tables.count == 3 && tables.boxes[0].slot == 2 && tables.boxes[1].slot == 5 && tables.boxes[2].slot == 7,
          "slot order");
    CHECK(tables.boxes[0].hue_min == 250 && tables.boxes[0].hue_span == 11 && tables.boxes[0].sat_min == 10 &&
              tables.boxes[0].sat_span == 190 && tables.boxes[0].val_min == 20 && tables.boxes[0].val_span == 220,
          "box of a wrapping hue");
    /* the lowest slot wins an overlap; a colour in no signature is 0 */
    CHECK(pyxy_classify(&tables, PYXY_RGB, 200, 60, 70) == 2, "red: slot 2 (and 5, 7)");
    CHECK(pyxy_classify(&tables, PYXY_RGB, 200, 20, 30) == 7, "red, too saturated for 2 and 5: slot 7");
    CHECK(pyxy_classify(&tables, PYXY_RGB, 20, 200, 30) == 7, "green: slot 7 only");
    /* an empty saturation interval accepts nothing and takes the slot's box away */
    pyxy_tables_add(&tables, 7, &no_saturation);
    CHECK(tables.count == 2 && pyxy_classify(&tables, PYXY_RGB, 20, 200, 30) == 0, "empty box");
    memset(sigs, 0, sizeof sigs);
    memset(used, 0, sizeof used);
    sigs[1] = sigs[4] = wrap;
    used[2] = used[5] = 1;
    test_every_colour(&tables, sigs, used, "wrapping hue, two slots");
    pyxy_tables_clear(&tables);
    CHECK(pyxy_classify(&tables, PYXY_RGB, 10, 20, 30) == 0, "nothing");
    CHECK(pyxy_classify(NULL, PYXY_RGB, 10, 20, 30) == 0, "NULL tables classify");
}

/* ------------------------------------------------------------------ frames */

static void config_of(const frame_case *c, pyxy_config *config)
{
    pyxy_config_default(config, &PYXY_SIGNATURE_TABLES, (uint16_t)c->width);
    config->min_run = (uint16_t)c->min_run;
    config->min_area = c->min_area;
    config->x0 = (uint16_t)c->x0;
    config->x1 = (uint16_t)c->x1;
    config->y0 = (uint16_t)c->y0;
    config->channels = (uint8_t)c->channels;
}

/* The error a frame must give with this build's limits, or PYXY_OK. */
static pyxy_result expected_result(const frame_case *c)
{
    if (c->x1 - c->x0 > PYXY_MAX_WIDTH) {
        return PYXY_E_WIDTH;
    }
    if (c->max_runs > PYXY_MAX_RUNS) {
        return PYXY_E_RUNS;
    }
    return PYXY_OK;
}

/* Field `field` (pyxy_blob_field) of a blob, as the vectors hold it. */
static int64_t blob_field(const pyxy_blob *b, unsigned field)
{
    switch (field) {
#if PYXY_MOMENTS
    case PYXY_FIELD_SUM_X:
        return b->sum_x;
    case PYXY_FIELD_SUM_Y:
        return b->sum_y;
    case PYXY_FIELD_SUM_XX:
        return b->sum_xx;
    case PYXY_FIELD_SUM_YY:
        return b->sum_yy;
    case PYXY_FIELD_SUM_XY:
        return b->sum_xy;
#endif
    case PYXY_FIELD_AREA:
        return b->area;
    case PYXY_FIELD_FIRST:
        return b->first;
    case PYXY_FIELD_LEFT:
        return b->left;
    case PYXY_FIELD_TOP:
        return b->top;
    case PYXY_FIELD_RIGHT:
        return b->right;
    case PYXY_FIELD_BOTTOM:
        return b->bottom;
    case PYXY_FIELD_SIGNATURE:
        return b->signature;
    case PYXY_FIELD_ANGLE:
        return b->angle;
    default:
        return -1;
    }
}

/* The blobs found are the numba kernel's records, field by field, in its order. */
static int blobs_equal(const frame_case *c, const pyxy_blob *found, size_t n)
{
    size_t i;
    unsigned f;
    if (n != c->count) {
        printf("  %u blobs, expected %u\n", (unsigned)n, (unsigned)c->count);
        return 0;
    }
    for (i = 0; i < n; ++i) {
        for (f = 0; f < PYXY_BLOB_FIELDS; ++f) {
            const int64_t expect = c->blobs[i * PYXY_BLOB_FIELDS + f];
            if (!PYXY_MOMENTS && f <= PYXY_FIELD_SUM_XY) {
                continue; /* no pixel sums in this build */
            }
            if (blob_field(&found[i], f) != expect) {
                printf("  blob %u field %u: %lld, expected %lld\n", (unsigned)i, f,
                       (long long)blob_field(&found[i], f), (long long)expect);
                return 0;
            }
        }
    }
    return 1;
}

static int blocks_equal(const pyxy_block *got, size_t n, const int64_t *expected, size_t count)
{
    size_t i;
    if (n != count) {
        printf("  %u blocks, expected %u\n", (unsigned)n, (unsigned)count);
        return 0;
    }
    for (i = 0; i < n; ++i) {
        const int64_t *e = expected + 7 * i;
        if (got[i].signature != e[0] || got[i].x != e[1] || got[i].y != e[2] || got[i].width != e[3] ||
            got[i].height != e[4] || got[i].angle != e[5] || got[i].area != e[6]) {
            printf("  block %u: (%u, %u, %u, %u, %u, %d, %lu), expected (%lld, %lld, %lld, %lld, %lld, %lld, %lld)\n",
                   (unsigned)i, got[i].signature, got[i].x, got[i].y, got[i].width, got[i].height, got[i].angle,
                   (unsigned long)got[i].area, (long long)e[0], (long long)e[1], (long long)e[2], (long long)e[3],
                   (long long)e[4], (long long)e[5], (long long)e[6]);
            return 0;
        }
    }
    return 1;
}

static void test_frame(const frame_case *c)
{
    const size_t stride = 3u * c->width;
    const pyxy_result expect = expected_result(c);
    pyxy_config config;
    pyxy_result result;
    size_t n = 12345, m, k, length;
    unsigned y;

    config_of(c, &config);
    result = pyxy_find_blobs(&state, &config, c->pixels, stride, c->y1 - c->y0, blobs, MAX_BLOBS, &n);
    CHECK(result == expect, "%s: whole frame gives %d, expected %d", c->name, result, expect);
    if (expect != PYXY_OK) {
        CHECK(n == 0, "%s: count after an error", c->name);
        /* the error is sticky until the next begin */
        CHECK(pyxy_push_row(&state, c->pixels) == expect || expect == PYXY_E_WIDTH, "%s: sticky", c->name);
        return;
    }
    CHECK(blobs_equal(c, blobs, n), "%s: blobs differ from the numba kernel's records", c->name);

    /* Row by row. */
    CHECK(pyxy_begin(&state, &config, blobs, MAX_BLOBS) == PYXY_OK, "%s: begin", c->name);
    for (y = c->y0; y < c->y1; ++y) {
        CHECK(pyxy_push_row(&state, c->pixels + y * stride) == PYXY_OK, "%s: row %u", c->name, y);
    }
    CHECK(pyxy_end(&state, &n) == PYXY_OK, "%s: end", c->name);
    CHECK(blobs_equal(c, blobs, n), "%s: streamed blobs differ", c->name);
    CHECK(pyxy_end(&state, &m) == PYXY_E_STATE && m == 0, "%s: end twice", c->name);
    CHECK(pyxy_push_row(&state, c->pixels) == PYXY_E_STATE, "%s: push after end", c->name);

    /* Python's selection, for each (max_blocks, per-signature cap). */
    for (k = 0; k < COUNT(c->selections); ++k) {
        const selection_case *s = &c->selections[k];
        size_t most = s->max_blocks < MAX_BLOBS ? s->max_blocks : MAX_BLOBS;
        memcpy(copy, blobs, n * sizeof blobs[0]);
        CHECK(pyxy_select(copy, n, s->max_per_signature, blocks, most, &m) == PYXY_OK, "%s: select", c->name);
        CHECK(blocks_equal(blocks, m, s->blocks, s->count), "%s: selection %u differs from Python's", c->name,
              (unsigned)k);
    }

    /* The wire, for the blocks of the first selection (no caps). */
    memcpy(copy, blobs, n * sizeof blobs[0]);
    pyxy_select(copy, n, PYXY_NO_LIMIT, blocks, MAX_BLOBS, &m);
    k = m < 20 ? m : 20;
    CHECK(pyxy_pixy1_frame_size(blocks, k) == c->pixy1_length, "%s: pixy1 size", c->name);
    CHECK(pyxy_pixy1_encode_frame(blocks, k, PYXY_LINK_UART, wire, sizeof wire, &length) == PYXY_OK &&
              length == c->pixy1_length && memcmp(wire, c->pixy1_uart, length) == 0,
          "%s: pixy1 uart bytes differ from pyxy.protocol.pixy1's", c->name);
    CHECK(pyxy_pixy1_encode_frame(blocks, k, PYXY_LINK_I2C, wire, sizeof wire, &length) == PYXY_OK &&
              length == c->pixy1_length && memcmp(wire, c->pixy1_uart, length) == 0,
          "%s: pixy1 i2c bytes", c->name);
    CHECK(pyxy_pixy1_encode_frame(blocks, k, PYXY_LINK_SPI, wire, sizeof wire, &length) == PYXY_OK &&
              length == c->pixy1_length && memcmp(wire, c->pixy1_spi, length) == 0,
          "%s: pixy1 spi bytes", c->name);
    if (c->pixy1_length > 0) {
        CHECK(pyxy_pixy1_encode_frame(blocks, k, PYXY_LINK_UART, wire, c->pixy1_length - 1, &length) ==
                      PYXY_E_BUFFER && length == 0,
              "%s: pixy1 short buffer", c->name);
    }
    for (k = 0; k < COUNT(PIXY2_REQUESTS); ++k) {
        CHECK(pyxy_pixy2_encode_blocks(blocks, m, PIXY2_REQUESTS[k][0], PIXY2_REQUESTS[k][1], wire, sizeof wire,
                                       &length) == PYXY_OK &&
                  length == c->pixy2_length[k] && memcmp(wire, c->pixy2[k], length) == 0,
              "%s: pixy2 reply %u differs from pyxy.protocol.pixy2's", c->name, (unsigned)k);
        CHECK(pyxy_pixy2_encode_blocks(blocks, m, PIXY2_REQUESTS[k][0], PIXY2_REQUESTS[k][1], wire,
                                       c->pixy2_length[k] - 1, &length) == PYXY_E_BUFFER,
              "%s: pixy2 short buffer", c->name);
    }

    /* A blob array too small: the largest blobs are kept. */
    if (n >= 2) {
        const size_t capacity = n / 2;
        result = pyxy_find_blobs(&state, &config, c->pixels, stride, c->y1 - c->y0, copy, capacity, &m);
        CHECK(result == PYXY_DROPPED && m == capacity && pyxy_dropped(&state) == n - capacity,
              "%s: small blob array gives %d, %u kept, %u dropped", c->name, result, (unsigned)m,
              (unsigned)pyxy_dropped(&state));
        pyxy_select(copy, m, PYXY_NO_LIMIT, blocks, capacity, &k);
        CHECK(blocks_equal(blocks, k, c->selections[0].blocks, capacity), "%s: kept blobs are not the largest",
              c->name);
    }
}

static void test_frames(void)
{
    size_t i;
    for (i = 0; i < COUNT(FRAME_CASES); ++i) {
        test_frame(&FRAME_CASES[i]);
    }
}

/* ------------------------------------------------------------------ errors */

static void test_errors(void)
{
    static const uint8_t row[3 * 8] = {0};
    pyxy_config config, bad;
    size_t n;
    pyxy_config_default(&config, &PYXY_SIGNATURE_TABLES, 8);

    /* one entry per bad field */
    bad = config;
    bad.min_run = 0;
    CHECK(pyxy_begin(&state, &bad, blobs, 1) == PYXY_E_ARGUMENT, "min_run 0");
    CHECK(pyxy_push_row(&state, row) == PYXY_E_ARGUMENT, "push after a failed begin");
    bad = config;
    bad.x0 = 8;
    CHECK(pyxy_begin(&state, &bad, blobs, 1) == PYXY_E_ARGUMENT, "x0 == x1");
    bad = config;
    bad.x1 = 9;
    CHECK(pyxy_begin(&state, &bad, blobs, 1) == PYXY_E_ARGUMENT, "x1 > frame_width");
    bad = config;
    bad.channels = 2;
    CHECK(pyxy_begin(&state, &bad, blobs, 1) == PYXY_E_ARGUMENT, "channels 2");
    bad = config;
    bad.tables = NULL;
    CHECK(pyxy_begin(&state, &bad, blobs, 1) == PYXY_E_NULL, "NULL tables");
    {
        pyxy_tables broken = PYXY_SIGNATURE_TABLES;
        broken.count = 200;
        bad = config;
        bad.tables = &broken;
        CHECK(pyxy_begin(&state, &bad, blobs, 1) == PYXY_E_ARGUMENT, "tables with 200 boxes");
    }
    CHECK(pyxy_begin(&state, &config, NULL, 1) == PYXY_E_NULL, "NULL blobs with capacity");
    CHECK(pyxy_begin(NULL, &config, blobs, 1) == PYXY_E_NULL, "NULL state");
    CHECK(pyxy_begin(&state, NULL, blobs, 1) == PYXY_E_NULL, "NULL config");
    bad = config;
    bad.frame_width = 65535;
    bad.x1 = (uint16_t)(PYXY_MAX_WIDTH + 1);
    CHECK(pyxy_begin(&state, &bad, blobs, 1) == PYXY_E_WIDTH, "wider than PYXY_MAX_WIDTH");
    bad.x0 = 1;
    CHECK(pyxy_begin(&state, &bad, blobs, 1) == PYXY_OK, "exactly PYXY_MAX_WIDTH");

    /* calls out of order */
    CHECK(pyxy_begin(&state, &config, NULL, 0) == PYXY_OK, "no blob array");
    CHECK(pyxy_push_row(&state, NULL) == PYXY_E_NULL, "NULL row");
    CHECK(pyxy_end(&state, &n) == PYXY_E_NULL, "end after a failed row");
    CHECK(pyxy_push_row(NULL, row) == PYXY_E_NULL && pyxy_end(NULL, NULL) == PYXY_E_NULL, "NULL state");
    CHECK(pyxy_dropped(NULL) == 0, "dropped of NULL");

    /* rows below y = 65535 */
    config.y0 = 65535;
    CHECK(pyxy_begin(&state, &config, blobs, 1) == PYXY_OK, "begin at y 65535");
    CHECK(pyxy_push_row(&state, row) == PYXY_OK, "row 65535");
    CHECK(pyxy_push_row(&state, row) == PYXY_E_HEIGHT, "row 65536");
    CHECK(pyxy_end(&state, &n) == PYXY_E_HEIGHT && n == 0, "end after the height error");

    /* an empty frame has no blobs */
    config.y0 = 0;
    CHECK(pyxy_find_blobs(&state, &config, NULL, 24, 0, blobs, 1, &n) == PYXY_OK && n == 0, "no rows");
    CHECK(pyxy_find_blobs(&state, &config, NULL, 24, 1, blobs, 1, &n) == PYXY_E_NULL, "NULL frame");
    CHECK(pyxy_config_default(NULL, NULL, 1) == PYXY_E_NULL, "config_default NULL");
}

/* ------------------------------------------------------------------ blocks and wire */

static void test_select_table(void)
{
    /* area, signature (83 = colour code 0o123), left, top, first; then the order expected */
    static const struct {
        uint32_t area;
        uint16_t signature, left, top;
        uint32_t first;
    } in[] = {
        {50, 2, 5, 5, 105}, {50, 1, 9, 9, 109}, {50, 1, 3, 9, 103}, {50, 1, 3, 2, 40},
        {80, 83, 0, 0, 0},  {80, 83, 20, 0, 20}, {10, 3, 0, 30, 900}, {50, 1, 3, 9, 102},
    };
    static const size_t order[] = {4, 5, 3, 7, 2, 1, 0, 6};
    size_t i, n;
    for (i = 0; i < COUNT(in); ++i) {
        memset(&copy[i], 0, sizeof copy[i]);
        copy[i].area = in[i].area;
        copy[i].signature = in[i].signature;
        copy[i].left = copy[i].right = in[i].left;
        copy[i].top = copy[i].bottom = in[i].top;
        copy[i].first = in[i].first;
    }
    CHECK(pyxy_select(copy, COUNT(in), PYXY_NO_LIMIT, blocks, MAX_BLOBS, &n) == PYXY_OK && n == COUNT(in), "select");
    for (i = 0; i < n; ++i) {
        CHECK(blocks[i].signature == in[order[i]].signature && blocks[i].x == in[order[i]].left &&
                  blocks[i].y == in[order[i]].top && blocks[i].area == in[order[i]].area,
              "position %u", (unsigned)i);
    }
    /* caps: one per signature (colour codes too), then at most three */
    CHECK(pyxy_select(copy, COUNT(in), 1, blocks, MAX_BLOBS, &n) == PYXY_OK && n == 4, "one each: %u", (unsigned)n);
    CHECK(blocks[0].signature == 83 && blocks[1].signature == 1 && blocks[2].signature == 2 &&
              blocks[3].signature == 3,
          "one each order");
    CHECK(pyxy_select(copy, COUNT(in), 1, blocks, 3, &n) == PYXY_OK && n == 3, "one each, three");
    CHECK(pyxy_select(copy, COUNT(in), 0, blocks, 3, &n) == PYXY_OK && n == 0, "cap 0");
    CHECK(pyxy_select(copy, 0, PYXY_NO_LIMIT, blocks, 3, &n) == PYXY_OK && n == 0, "no blobs");
    CHECK(pyxy_select(NULL, 1, PYXY_NO_LIMIT, blocks, 3, &n) == PYXY_E_NULL, "NULL blobs");
    CHECK(pyxy_select(copy, 1, PYXY_NO_LIMIT, NULL, 3, &n) == PYXY_E_NULL, "NULL out");
}

static void test_wire_captures(void)
{
    /* Real captures (shared/spec/wire-protocols.md): a Pixy 1 colour-code frame over UART, a Pixy2 reply over I2C. */
    static const uint8_t pixy1[] = {0x55, 0xaa, 0x56, 0xaa, 0x51, 0x03, 0xe3, 0x00, 0x11,
                                    0x01, 0xaa, 0x00, 0x19, 0x00, 0x08, 0x00, 0x92, 0x00};
    static const uint8_t pixy2[] = {0xaf, 0xc1, 0x21, 0x0e, 0x8b, 0x02, 0x01, 0x00, 0x80, 0x00,
                                    0x4e, 0x00, 0x30, 0x00, 0x28, 0x00, 0x00, 0x00, 0x65, 0xff};
    pyxy_block cc = {0, 0343, 273, 170, 25, 8, 146, 0, 0};
    pyxy_block one = {0, 1, 128, 78, 48, 40, 0, 101, 255};
    pyxy_block bad;
    size_t length;
    CHECK(pyxy_pixy1_encode_frame(&cc, 1, PYXY_LINK_UART, wire, sizeof wire, &length) == PYXY_OK &&
              length == sizeof pixy1 && memcmp(wire, pixy1, length) == 0,
          "pixy1 capture");
    CHECK(pyxy_pixy2_encode_blocks(&one, 1, 0xff, 0xff, wire, sizeof wire, &length) == PYXY_OK &&
              length == sizeof pixy2 && memcmp(wire, pixy2, length) == 0,
          "pixy2 capture");
    CHECK(pyxy_pixy2_encode_blocks(&one, 1, 0xfe, 0xff, wire, sizeof wire, &length) == PYXY_OK && length == 6 &&
              wire[3] == 0 && wire[4] == 0 && wire[5] == 0,
          "pixy2 sigmap without signature 1: an empty reply");
    CHECK(pyxy_pixy2_encode_blocks(&cc, 1, 0x80, 0xff, wire, sizeof wire, &length) == PYXY_OK && length == 20,
          "pixy2 colour codes");
    CHECK(pyxy_pixy2_encode_blocks(&one, 1, 0xff, 0, wire, sizeof wire, &length) == PYXY_OK && length == 6,
          "pixy2 max_blocks 0");
    CHECK(pyxy_pixy2_encode_blocks(&one, 1, 0xff, 0xff, NULL, 0, &length) == PYXY_E_NULL, "pixy2 NULL");
    CHECK(pyxy_pixy1_encode_frame(&cc, 0, PYXY_LINK_UART, NULL, 0, &length) == PYXY_OK && length == 0,
          "pixy1 empty frame sends nothing");
    bad = one;
    bad.signature = 0;
    CHECK(pyxy_pixy1_encode_frame(&bad, 1, PYXY_LINK_UART, wire, sizeof wire, &length) == PYXY_E_BLOCK,
          "pixy1 signature 0");
    bad = one;
    bad.angle = 5;
    CHECK(pyxy_pixy1_encode_frame(&bad, 1, PYXY_LINK_UART, wire, sizeof wire, &length) == PYXY_E_BLOCK,
          "pixy1 normal block with an angle");
    CHECK(pyxy_pixy1_encode_frame(&one, 1, (pyxy_link)7, wire, sizeof wire, &length) == PYXY_E_ARGUMENT,
          "pixy1 unknown link");
    CHECK(pyxy_pixy1_encode_frame(NULL, 1, PYXY_LINK_UART, wire, sizeof wire, &length) == PYXY_E_NULL,
          "pixy1 NULL blocks");
}

static void test_sizes(void)
{
    unsigned f;
    CHECK(pyxy_sizeof_state() == sizeof(pyxy_state), "state size");
    CHECK(pyxy_sizeof_blob() == sizeof(pyxy_blob) && pyxy_sizeof_block() == sizeof(pyxy_block) &&
              pyxy_sizeof_tables() == sizeof(pyxy_tables),
          "struct sizes");
    /* RAW_BLOB_DTYPE's offsets (src/pyxy/_kernels/blobs.py), or no field without moments */
    for (f = 0; f < PYXY_BLOB_FIELDS; ++f) {
        static const size_t offsets[PYXY_BLOB_FIELDS] = {0, 8, 16, 24, 32, 40, 44, 48, 50, 52, 54, 56, 58};
        const size_t expect = PYXY_MOMENTS ? offsets[f] : f <= PYXY_FIELD_SUM_XY ? (size_t)-1 : offsets[f] - 40;
        CHECK(pyxy_blob_offset(f) == expect, "offset of field %u: %u", f, (unsigned)pyxy_blob_offset(f));
    }
    CHECK(pyxy_blob_offset(PYXY_BLOB_FIELDS) == (size_t)-1, "no field 13");
    CHECK(!PYXY_MOMENTS || sizeof(pyxy_blob) == 64, "blob size with moments");
    CHECK(pyxy_max_width() == PYXY_MAX_WIDTH && pyxy_max_runs() == PYXY_MAX_RUNS && pyxy_max_open() == PYXY_MAX_OPEN,
          "limits");
    CHECK(pyxy_sizeof_config() == sizeof(pyxy_config), "config size");
    CHECK(pyxy_config_offset(PYXY_CONFIG_TABLES) == offsetof(pyxy_config, tables) &&
              pyxy_config_offset(PYXY_CONFIG_MIN_AREA) == offsetof(pyxy_config, min_area) &&
              pyxy_config_offset(PYXY_CONFIG_MIN_RUN) == offsetof(pyxy_config, min_run) &&
              pyxy_config_offset(PYXY_CONFIG_FRAME_WIDTH) == offsetof(pyxy_config, frame_width) &&
              pyxy_config_offset(PYXY_CONFIG_X0) == offsetof(pyxy_config, x0) &&
              pyxy_config_offset(PYXY_CONFIG_X1) == offsetof(pyxy_config, x1) &&
              pyxy_config_offset(PYXY_CONFIG_Y0) == offsetof(pyxy_config, y0) &&
              pyxy_config_offset(PYXY_CONFIG_CHANNELS) == offsetof(pyxy_config, channels),
          "config offsets");
    CHECK(pyxy_config_offset(PYXY_CONFIG_FIELDS) == (size_t)-1, "no config field 8");
}

/* A program built from this header with these limits passes; one built with others (issue: a 320-wide header's
 * 50,640-byte state against a library's larger one) gets PYXY_E_BUILD instead of overrunning its state. */
static void test_check_build(void)
{
    CHECK(pyxy_abi_version() == PYXY_ABI_VERSION, "ABI version");
    CHECK(PYXY_CHECK_BUILD() == PYXY_OK, "the same build");
    CHECK(pyxy_check_build(PYXY_ABI_VERSION + 1u, sizeof(pyxy_state), sizeof(pyxy_blob), PYXY_MAX_WIDTH) ==
              PYXY_E_BUILD,
          "another ABI version");
    CHECK(pyxy_check_build(PYXY_ABI_VERSION, sizeof(pyxy_state) - 1u, sizeof(pyxy_blob), PYXY_MAX_WIDTH) ==
              PYXY_E_BUILD,
          "another state size");
    CHECK(pyxy_check_build(PYXY_ABI_VERSION, sizeof(pyxy_state), sizeof(pyxy_blob) + 8u, PYXY_MAX_WIDTH) ==
              PYXY_E_BUILD,
          "another blob size");
    CHECK(pyxy_check_build(PYXY_ABI_VERSION, sizeof(pyxy_state), sizeof(pyxy_blob), PYXY_MAX_WIDTH + 1u) ==
              PYXY_E_BUILD,
          "another width");
}

int main(void)
{
    printf("pyxy C tests: PYXY_MAX_WIDTH %u, PYXY_MAX_RUNS %u, PYXY_MOMENTS %d, PYXY_ROW_CHUNK %d, "
           "sizeof(pyxy_state) %u bytes\n",
           (unsigned)PYXY_MAX_WIDTH, (unsigned)PYXY_MAX_RUNS, PYXY_MOMENTS, PYXY_ROW_CHUNK,
           (unsigned)sizeof(pyxy_state));
    test_division_tables();
    test_hsv();
    test_tables();
    test_frames();
    test_errors();
    test_select_table();
    test_wire_captures();
    test_sizes();
    test_check_build();
    printf("%u passed, %u failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
