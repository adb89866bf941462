/*
 * fuzz_pyxy.c: libFuzzer target for the frame and wire paths of the pyxy C kernel.
 *
 * Built by `make fuzz` with PYXY_MAX_WIDTH=64 (so frames stay small and
 * fast) under AddressSanitizer and UndefinedBehaviorSanitizer; `make
 * fuzz-run FUZZ_SECONDS=N` runs it for N seconds (CI does).
 *
 * One input is read as:
 *   bytes 0..11   width, height, min_run, min_area, channels, x0, x1, y0, rows,
 *                 blob capacity, selection caps, wire buffer size
 *   bytes 12..23  two signatures' thresholds (6 bytes each) -> the tables (one slot may get both)
 *   the rest      pixels (repeated to fill the frame), also read as blocks for the encoders
 *
 * Checked on every input (abort() on a failure, which libFuzzer reports):
 *   - no crash, no undefined behaviour, no read or write out of bounds;
 *   - every pixel's signature, one at a time (pyxy_classify) and by rows in
 *     chunks (pyxy_classify_row, built with PYXY_ROW_CHUNK=24), is the lowest
 *     slot whose thresholds hold pyxy_hsv's levels, tested here on the
 *     thresholds themselves (the last ones given for a slot);
 *   - the blobs equal those of a plain flood fill written here (4-connected
 *     components of each signature's run-filtered mask, area >= min_area),
 *     with the same areas, boxes, first pixels and pixel sums;
 *   - a blob array too small keeps exactly the blobs that come first in pyxy_select's order;
 *   - pyxy_select's blocks are in order and respect the caps;
 *   - encoded Pixy 1 / Pixy2 bytes parse back to the blocks with good checksums,
 *     or the encoder says why not (buffer too small, a block it cannot carry).
 */
#include <stdlib.h>
#include <string.h>

#include "pyxy_internal.h"

#define W_MAX PYXY_MAX_WIDTH
#define H_MAX 32
#define CAPACITY (W_MAX * H_MAX)

static pyxy_state state;
static uint8_t frame[H_MAX][W_MAX][3];
static uint8_t classes[H_MAX][W_MAX];
static int label[H_MAX][W_MAX];
static pyxy_blob found[CAPACITY], kept[CAPACITY], expected[CAPACITY];
static pyxy_block blocks[CAPACITY];
static int stack[CAPACITY][2];
static uint8_t wire[4096];
static uint8_t row_classes[W_MAX];
static pyxy_signature slot_sig[PYXY_MAX_SIGNATURES + 1]; /* the thresholds each slot was last given */
static int slot_set[PYXY_MAX_SIGNATURES + 1];

#define REQUIRE(cond)    \
    do {                 \
        if (!(cond)) {   \
            abort();     \
        }                \
    } while (0)

/* The signature of levels (h, s, v) straight from the thresholds: the lowest slot that holds them. */
static unsigned by_thresholds(const uint8_t hsv[3])
{
    unsigned slot;
    for (slot = 1; slot <= PYXY_MAX_SIGNATURES; ++slot) {
        const pyxy_signature *t = &slot_sig[slot];
        const int in_hue = t->hue_min <= t->hue_max ? hsv[0] >= t->hue_min && hsv[0] <= t->hue_max
                                                    : hsv[0] >= t->hue_min || hsv[0] <= t->hue_max;
        if (slot_set[slot] && in_hue && hsv[1] >= t->sat_min && hsv[1] <= t->sat_max && hsv[2] >= t->val_min &&
            hsv[2] <= t->val_max) {
            return slot;
        }
    }
    return 0;
}

/* Rows classified in chunks and pixel by pixel agree, and with the thresholds. */
static void check_classes(const pyxy_tables *tables, pyxy_channels channels, unsigned width, unsigned height)
{
    unsigned x, y;
    for (y = 0; y < height; ++y) {
        REQUIRE(pyxy_classify_row(tables, channels, &frame[y][0][0], width, row_classes) == PYXY_OK);
        for (x = 0; x < width; ++x) {
            const uint8_t *p = frame[y][x];
            uint8_t hsv[3];
            if (channels == PYXY_BGR) {
                pyxy_hsv(p[2], p[1], p[0], hsv);
            } else {
                pyxy_hsv(p[0], p[1], p[2], hsv);
            }
            REQUIRE(pyxy_classify(tables, channels, p[0], p[1], p[2]) == by_thresholds(hsv));
            REQUIRE(row_classes[x] == by_thresholds(hsv));
        }
    }
}

static int before(const void *a, const void *b)
{
    const pyxy_blob *x = (const pyxy_blob *)a, *y = (const pyxy_blob *)b;
    return pyxy_blob_before(x, y) ? -1 : pyxy_blob_before(y, x) ? 1 : 0;
}

static int same_blob(const pyxy_blob *a, const pyxy_blob *b)
{
    return a->signature == b->signature && a->area == b->area && a->left == b->left && a->top == b->top &&
           a->right == b->right && a->bottom == b->bottom && a->first == b->first && a->sum_x == b->sum_x &&
           a->sum_y == b->sum_y && a->sum_xx == b->sum_xx && a->sum_yy == b->sum_yy && a->sum_xy == b->sum_xy;
}

/* The blobs by a plain flood fill over the run-filtered classes; returns how many. */
static size_t flood_fill(const pyxy_config *config, unsigned y1)
{
    unsigned x, y;
    size_t n = 0;
    for (y = config->y0; y < y1; ++y) {
        unsigned start = config->x0;
        for (x = config->x0; x < config->x1; ++x) {
            classes[y][x] = (uint8_t)pyxy_classify(config->tables, (pyxy_channels)config->channels, frame[y][x][0],
                                                   frame[y][x][1], frame[y][x][2]);
            label[y][x] = -1;
        }
        for (x = config->x0 + 1; x <= config->x1; ++x) { /* drop runs shorter than min_run */
            if (x == config->x1 || classes[y][x] != classes[y][start]) {
                if (x - start < config->min_run) {
                    memset(&classes[y][start], 0, x - start);
                }
                start = x;
            }
        }
    }
    for (y = config->y0; y < y1; ++y) {
        for (x = config->x0; x < config->x1; ++x) {
            pyxy_blob b;
            int top = 0;
            const uint8_t sig = classes[y][x];
            if (sig == 0 || label[y][x] >= 0) {
                continue;
            }
            memset(&b, 0, sizeof b);
            b.signature = sig;
            b.left = b.right = (uint16_t)x;
            b.top = b.bottom = (uint16_t)y;
            b.first = y * config->frame_width + x;
            label[y][x] = (int)n;
            stack[top][0] = (int)x;
            stack[top][1] = (int)y;
            ++top;
            while (top > 0) {
                static const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
                const int px = stack[top - 1][0], py = stack[top - 1][1];
                int k;
                --top;
                b.area++;
                b.sum_x += px;
                b.sum_y += py;
                b.sum_xx += (int64_t)px * px;
                b.sum_yy += (int64_t)py * py;
                b.sum_xy += (int64_t)px * py;
                b.left = (uint16_t)(px < b.left ? px : b.left);
                b.right = (uint16_t)(px > b.right ? px : b.right);
                b.bottom = (uint16_t)(py > b.bottom ? py : b.bottom);
                for (k = 0; k < 4; ++k) {
                    const int nx = px + dx[k], ny = py + dy[k];
                    if (nx < config->x0 || nx >= config->x1 || ny < config->y0 || ny >= (int)y1) {
                        continue;
                    }
                    if (classes[ny][nx] == sig && label[ny][nx] < 0) {
                        label[ny][nx] = (int)n;
                        stack[top][0] = nx;
                        stack[top][1] = ny;
                        ++top;
                    }
                }
            }
            if (b.area >= config->min_area) {
                expected[n++] = b;
            }
        }
    }
    return n;
}

static unsigned get16(const uint8_t *p, int big_endian)
{
    return big_endian ? (unsigned)p[0] << 8 | p[1] : (unsigned)p[1] << 8 | p[0];
}

static void check_pixy1(const pyxy_block *b, size_t n, pyxy_link link, size_t capacity)
{
    const int be = link == PYXY_LINK_SPI;
    const size_t size = pyxy_pixy1_frame_size(b, n);
    size_t length = 1, i, at = 2, bad = 0;
    pyxy_result r = pyxy_pixy1_encode_frame(b, n, link, wire, capacity, &length);
    for (i = 0; i < n; ++i) {
        bad += b[i].signature == 0 || (b[i].signature <= 7 && b[i].angle != 0);
    }
    if (bad) {
        REQUIRE(r == PYXY_E_BLOCK && length == 0);
        return;
    }
    if (size > capacity) {
        REQUIRE(r == PYXY_E_BUFFER && length == 0);
        return;
    }
    REQUIRE(r == PYXY_OK && length == size);
    if (n == 0) {
        return;
    }
    REQUIRE(get16(wire, be) == 0xaa55u);
    for (i = 0; i < n; ++i) {
        const int cc = b[i].signature > 7;
        unsigned sum = 0, k;
        REQUIRE(get16(wire + at, be) == (cc ? 0xaa56u : 0xaa55u));
        for (k = 0; k < (cc ? 6u : 5u); ++k) {
            sum += get16(wire + at + 4 + 2 * k, be);
        }
        REQUIRE(get16(wire + at + 2, be) == (sum & 0xffffu));
        REQUIRE(get16(wire + at + 4, be) == b[i].signature && get16(wire + at + 6, be) == b[i].x);
        REQUIRE(get16(wire + at + 12, be) == b[i].height);
        at += cc ? 16 : 14;
    }
    REQUIRE(at == size);
}

static void check_pixy2(const pyxy_block *b, size_t n, uint8_t sigmap, uint8_t most, size_t capacity)
{
    size_t length = 1, i, m = 0, payload;
    unsigned sum = 0;
    const size_t limit = most < 18 ? most : 18;
    pyxy_result r = pyxy_pixy2_encode_blocks(b, n, sigmap, most, wire, capacity, &length);
    for (i = 0; i < n && m < limit; ++i) {
        const unsigned s = b[i].signature;
        m += s != 0 && (s > 7 ? (sigmap & 0x80) != 0 : ((sigmap >> (s - 1)) & 1u) != 0);
    }
    if (6 + 14 * m > capacity) {
        REQUIRE(r == PYXY_E_BUFFER && length == 0);
        return;
    }
    REQUIRE(r == PYXY_OK && length == 6 + 14 * m);
    REQUIRE(wire[0] == 0xaf && wire[1] == 0xc1 && wire[2] == 0x21 && wire[3] == 14 * m);
    payload = 14 * m;
    for (i = 0; i < payload; ++i) {
        sum += wire[6 + i];
    }
    REQUIRE(get16(wire + 4, 0) == (sum & 0xffffu));
    for (i = 0; i < m; ++i) {
        const unsigned s = get16(wire + 6 + 14 * i, 0);
        REQUIRE(s != 0 && (s > 7 ? (sigmap & 0x80) != 0 : ((sigmap >> (s - 1)) & 1u) != 0));
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    pyxy_tables tables;
    pyxy_config config;
    pyxy_signature sig;
    size_t n = 0, m = 0, k, i, capacity, rest;
    unsigned width, height, rows, x, y, c;
    pyxy_result r;
    const uint8_t *pixels;

    if (size < 24) {
        return 0;
    }
    width = 1u + data[0] % W_MAX;
    height = 1u + data[1] % H_MAX;
    REQUIRE(pyxy_tables_clear(&tables) == PYXY_OK);
    memset(slot_set, 0, sizeof slot_set);
    for (i = 0; i < 2; ++i) {
        const unsigned slot = 1u + data[4 + i] % 7u;
        memcpy(&sig, data + 12 + 6 * i, sizeof sig);
        REQUIRE(pyxy_tables_add(&tables, slot, &sig) == PYXY_OK);
        slot_sig[slot] = sig;
        slot_set[slot] = 1;
    }
    pyxy_config_default(&config, &tables, (uint16_t)width);
    config.min_run = (uint16_t)(1u + data[2] % 4u);
    config.min_area = data[3] % 16u;
    config.channels = (uint8_t)(data[4] >> 7);
    config.x0 = (uint16_t)(data[6] % width);
    config.x1 = (uint16_t)(config.x0 + 1u + data[7] % (width - config.x0));
    config.y0 = (uint16_t)(data[8] % height);
    rows = data[9] % (height - config.y0 + 1u);
    capacity = data[10] & 0x80 ? CAPACITY : (size_t)(data[10] & 0x7f);

    pixels = data + 24;
    rest = size - 24;
    for (y = 0; y < height; ++y) {
        for (x = 0; x < width; ++x) {
            for (c = 0; c < 3; ++c) {
                frame[y][x][c] = rest ? pixels[((y * width + x) * 3 + c) % rest] : 0;
            }
        }
    }

    check_classes(&tables, (pyxy_channels)config.channels, width, height);

    /* The frame path, whole and row by row, against the flood fill. */
    r = pyxy_find_blobs(&state, &config, &frame[0][0][0], sizeof frame[0], rows, found, CAPACITY, &n);
    REQUIRE(r == PYXY_OK);
    m = flood_fill(&config, config.y0 + rows);
    REQUIRE(n == m);
    qsort(found, n, sizeof found[0], before);
    qsort(expected, m, sizeof expected[0], before);
    for (i = 0; i < n; ++i) {
        REQUIRE(same_blob(&found[i], &expected[i]));
    }
    REQUIRE(pyxy_begin(&state, &config, kept, capacity) == PYXY_OK);
    for (y = 0; y < rows; ++y) {
        REQUIRE(pyxy_push_row(&state, &frame[config.y0 + y][0][0]) == PYXY_OK);
    }
    r = pyxy_end(&state, &k);
    REQUIRE(r == (n > capacity ? PYXY_DROPPED : PYXY_OK));
    REQUIRE(k == (n < capacity ? n : capacity) && pyxy_dropped(&state) == (n > k ? n - k : 0));
    qsort(kept, k, sizeof kept[0], before);
    for (i = 0; i < k; ++i) {
        REQUIRE(same_blob(&kept[i], &found[i])); /* the first k in order */
    }

    /* Selection: in order, within the caps. */
    {
        const size_t per_signature = data[11] & 0x80 ? PYXY_NO_LIMIT : (size_t)(data[11] & 7u);
        const size_t most = data[11] & 0x40 ? CAPACITY : (size_t)((data[11] >> 3) & 7u);
        size_t counts[8] = {0};
        REQUIRE(pyxy_select(found, n, per_signature, blocks, most, &k) == PYXY_OK);
        REQUIRE(k <= most && k <= n);
        for (i = 0; i < k; ++i) {
            REQUIRE(blocks[i].signature >= 1 && blocks[i].signature <= 7);
            counts[blocks[i].signature]++;
            REQUIRE(per_signature == PYXY_NO_LIMIT || counts[blocks[i].signature] <= per_signature);
            REQUIRE(i == 0 || blocks[i - 1].area >= blocks[i].area);
            REQUIRE(blocks[i].x >= config.x0 && blocks[i].x < config.x1 && blocks[i].width >= 1);
        }
        if (per_signature == PYXY_NO_LIMIT) {
            REQUIRE(k == (n < most ? n : most));
        }
    }

    /* The wire path: the selected blocks, then the input itself read as blocks. */
    {
        const size_t buffer = (size_t)data[9] * 4u + data[10];
        const size_t n_raw = rest / sizeof(pyxy_block) < CAPACITY ? rest / sizeof(pyxy_block) : CAPACITY;
        pyxy_block *raw = blocks + k;
        if (n_raw > CAPACITY - k) {
            return 0;
        }
        memcpy(raw, pixels, n_raw * sizeof(pyxy_block));
        check_pixy1(blocks, k, (pyxy_link)(data[2] % 3u), buffer < sizeof wire ? buffer : sizeof wire);
        check_pixy1(raw, n_raw, (pyxy_link)(data[3] % 3u), buffer < sizeof wire ? buffer : sizeof wire);
        check_pixy2(blocks, k, data[12], data[13], buffer < sizeof wire ? buffer : sizeof wire);
        check_pixy2(raw, n_raw, data[14], data[15], buffer < sizeof wire ? buffer : sizeof wire);
    }
    return 0;
}
