/*
 * pyxy_blobs.c: classify, run-length filter and blob assembly, one row at a time.
 *
 * The algorithm of pyxy._kernels.blobs.find_band, so the blobs and the order
 * they finish in are the same as the numba kernel's:
 *
 *   row --pyxy_signature_of per pixel (PYXY_ROW_CHUNK = 0), or pyxy_classify_chunk
 *       per chunk, eight equal signatures skipped at a time--> segments
 *       (maximal stretches of one signature)
 *   segments --signature != 0, length >= min_run--> runs, as they end (add_run):
 *       join every blob of the previous row that the run touches (same
 *       signature, a shared column): union-find with path halving, the
 *       first blob found absorbing the others; or open a new blob
 *   end of row (end_row): point this row's runs at their roots; blobs of the
 *       previous row that no run of this row continued are finished, written
 *       out when area >= min_area, and their slots (and absorbed ones) freed
 *
 * At most two rows of runs refer to open blobs, so PYXY_MAX_OPEN =
 * 2 * PYXY_MAX_RUNS slots never run out, and each run's pixel sums are added
 * in closed form, so the per-pixel work is the classification and one compare.
 */
#include <string.h>

#include "pyxy_internal.h"

/* Compile-time checks (a negative array size fails the build). */
typedef char pyxy_check_index_type[(PYXY_MAX_OPEN < PYXY_INDEX_MAX) ? 1 : -1];
typedef char pyxy_check_width[(PYXY_MAX_WIDTH >= 1 && PYXY_MAX_WIDTH <= 65535) ? 1 : -1];
typedef char pyxy_check_runs[(PYXY_MAX_RUNS >= 1 && PYXY_MAX_RUNS <= 65535) ? 1 : -1];
typedef char pyxy_check_chunk[(PYXY_ROW_CHUNK >= 0 && PYXY_ROW_CHUNK <= 4096) ? 1 : -1];
#if PYXY_MOMENTS
/* The layout RAW_BLOB_DTYPE (src/pyxy/_kernels/blobs.py) mirrors; pyxy.native checks it again at load time. */
typedef char pyxy_check_blob_layout[(sizeof(pyxy_blob) == 64 && offsetof(pyxy_blob, sum_y) == 8 &&
                                     offsetof(pyxy_blob, sum_xy) == 32 && offsetof(pyxy_blob, area) == 40 &&
                                     offsetof(pyxy_blob, first) == 44 && offsetof(pyxy_blob, left) == 48 &&
                                     offsetof(pyxy_blob, signature) == 56 && offsetof(pyxy_blob, angle) == 58)
                                        ? 1
                                        : -1];
#endif

#define PYXY_IDLE 0
#define PYXY_RUNNING 1
#define PYXY_NONE ((PYXY_INDEX_T)PYXY_INDEX_MAX)

static pyxy_result pyxy_fail(pyxy_state *state, pyxy_result error)
{
    state->status = (int)error;
    return error;
}

static PYXY_INDEX_T pyxy_root(PYXY_INDEX_T *parent, PYXY_INDEX_T slot)
{
    while (parent[slot] != slot) {
        parent[slot] = parent[parent[slot]];
        slot = parent[slot];
    }
    return slot;
}

/* Fold blob `from` into blob `into`. */
static void pyxy_merge(pyxy_blob *into, const pyxy_blob *from)
{
    into->area += from->area;
    if (from->left < into->left) {
        into->left = from->left;
    }
    if (from->top < into->top) {
        into->top = from->top;
    }
    if (from->right > into->right) {
        into->right = from->right;
    }
    if (from->bottom > into->bottom) {
        into->bottom = from->bottom;
    }
#if PYXY_MOMENTS
    into->sum_x += from->sum_x;
    into->sum_y += from->sum_y;
    into->sum_xx += from->sum_xx;
    into->sum_yy += from->sum_yy;
    into->sum_xy += from->sum_xy;
#endif
    if (from->first < into->first) {
        into->first = from->first;
    }
}

/* A finished blob: into the caller's array, or in place of the last-ordered one there when it is full. */
static void pyxy_emit(pyxy_state *state, const pyxy_blob *blob)
{
    size_t i, worst;
    if (state->count < state->capacity) {
        state->out[state->count++] = *blob;
        return;
    }
    state->dropped++;
    if (state->capacity == 0) {
        return;
    }
    worst = 0;
    for (i = 1; i < state->capacity; ++i) {
        if (pyxy_blob_before(&state->out[worst], &state->out[i])) {
            worst = i;
        }
    }
    if (pyxy_blob_before(blob, &state->out[worst])) {
        state->out[worst] = *blob;
    }
}

#if PYXY_MOMENTS
/*
 * Sum of k^2 for k = 0..n <= 65535: n (n + 1) (2n + 1) / 6 with 32-bit
 * divisions only (a 64-bit one is a slow library call on a Cortex-M0):
 * t = n (n + 1) / 2 fits 32 bits, and 3 divides t or 2n + 1.
 */
static uint64_t pyxy_sum_squares(uint32_t n)
{
    const uint32_t t = n * (n + 1u) / 2u; /* n (n + 1) < 2^32 for n <= 65535 */
    const uint32_t odd = 2u * n + 1u;
    return t % 3u == 0 ? (uint64_t)(t / 3u) * odd : (uint64_t)t * (odd / 3u);
}
#endif

#if PYXY_ROW_CHUNK > 0
/* Bytes p[0..7] as a little-endian word (compilers make this one load on little-endian machines). */
static inline uint64_t pyxy_load64(const uint8_t *p)
{
    return (uint64_t)p[0] | (uint64_t)p[1] << 8 | (uint64_t)p[2] << 16 | (uint64_t)p[3] << 24 |
           (uint64_t)p[4] << 32 | (uint64_t)p[5] << 40 | (uint64_t)p[6] << 48 | (uint64_t)p[7] << 56;
}
#endif

/* A kept run start..end of `signature` on row state->y. */
static pyxy_result pyxy_add_run(pyxy_state *state, unsigned start, unsigned end, unsigned signature)
{
    const unsigned cur = state->cur;
    const pyxy_run *prev = state->runs[cur ^ 1u];
    const unsigned n_prev = state->n_runs[cur ^ 1u];
    const unsigned n_cur = state->n_runs[cur];
    const uint32_t y = state->y;
    const uint32_t n = (uint32_t)(end - start + 1);
    PYXY_INDEX_T *parent = state->parent;
    PYXY_INDEX_T label = PYXY_NONE;
    pyxy_blob *blob;
    pyxy_run *run;
    unsigned j = state->prev_pos;
    unsigned k;

    if (n_cur >= PYXY_MAX_RUNS) {
        return PYXY_E_RUNS;
    }
    /* Runs of the previous row are sorted and disjoint: skip those ending before this run. */
    while (j < n_prev && prev[j].end < start) {
        ++j;
    }
    state->prev_pos = (uint16_t)j;
    for (k = j; k < n_prev && prev[k].start <= end; ++k) {
        PYXY_INDEX_T root;
        if (prev[k].signature != signature) {
            continue;
        }
        root = pyxy_root(parent, prev[k].slot);
        if (label == PYXY_NONE) {
            label = root;
        } else if (root != label) {
            parent[root] = label;
            pyxy_merge(&state->slots[label], &state->slots[root]);
            state->merged[state->n_merged++] = root; /* freed at the end of the row */
        }
    }
    if (label == PYXY_NONE) {
        if (state->n_free > 0) {
            label = state->free_slots[--state->n_free];
        } else if (state->n_fresh < PYXY_MAX_OPEN) {
            label = (PYXY_INDEX_T)state->n_fresh++;
        } else {
            return PYXY_E_BLOBS;
        }
        parent[label] = label;
        blob = &state->slots[label];
        blob->signature = (uint16_t)signature;
        blob->area = 0;
        blob->left = (uint16_t)start;
        blob->top = (uint16_t)y;
        blob->right = (uint16_t)end;
        blob->bottom = (uint16_t)y;
        blob->angle = 0;
        blob->first = y * state->config.frame_width + start;
#if PYXY_MOMENTS
        blob->sum_x = blob->sum_y = blob->sum_xx = blob->sum_yy = blob->sum_xy = 0;
#endif
    }
    blob = &state->slots[label];
    blob->area += n;
    if (start < blob->left) {
        blob->left = (uint16_t)start;
    }
    if (end > blob->right) {
        blob->right = (uint16_t)end;
    }
    blob->bottom = (uint16_t)y;
#if PYXY_MOMENTS
    {
        /* Closed-form sums over x = start..end on row y, in unsigned arithmetic (each fits int64). */
        const uint64_t sum_x = (uint64_t)(start + end) * n / 2;
        const uint64_t sum_xx = pyxy_sum_squares(end) - (start > 0 ? pyxy_sum_squares(start - 1) : 0);
        blob->sum_x += (int64_t)sum_x;
        blob->sum_y += (int64_t)((uint64_t)y * n);
        blob->sum_xx += (int64_t)sum_xx;
        blob->sum_yy += (int64_t)((uint64_t)y * y * n);
        blob->sum_xy += (int64_t)((uint64_t)y * sum_x);
    }
#endif
    run = &state->runs[cur][n_cur];
    run->start = (uint16_t)start;
    run->end = (uint16_t)end;
    run->slot = label;
    run->signature = (uint8_t)signature;
    state->n_runs[cur] = (uint16_t)(n_cur + 1);
    return PYXY_OK;
}

/* After the last run of row state->y (none for the closing call from pyxy_end). */
static void pyxy_end_row(pyxy_state *state)
{
    const unsigned cur = state->cur;
    pyxy_run *runs = state->runs[cur];
    const pyxy_run *prev = state->runs[cur ^ 1u];
    const unsigned n_cur = state->n_runs[cur];
    const unsigned n_prev = state->n_runs[cur ^ 1u];
    PYXY_INDEX_T *parent = state->parent;
    const uint16_t stamp = (uint16_t)(state->stamp + 1u);
    unsigned i;

    state->stamp = stamp;
    /* This row's runs point at their roots; those blobs are continued. */
    for (i = 0; i < n_cur; ++i) {
        PYXY_INDEX_T root = pyxy_root(parent, runs[i].slot);
        runs[i].slot = root;
        state->seen[root] = stamp;
    }
    /* Blobs of the previous row that nothing continued are finished (once each). */
    for (i = 0; i < n_prev; ++i) {
        PYXY_INDEX_T root = pyxy_root(parent, prev[i].slot);
        if (state->seen[root] != stamp) {
            state->seen[root] = stamp;
            if (state->slots[root].area >= state->config.min_area) {
                pyxy_emit(state, &state->slots[root]);
            }
            state->free_slots[state->n_free++] = root;
        }
    }
    for (i = 0; i < state->n_merged; ++i) {
        state->free_slots[state->n_free++] = state->merged[i];
    }
    state->n_merged = 0;
    state->cur = (uint8_t)(cur ^ 1u);
    state->n_runs[cur ^ 1u] = 0;
    state->prev_pos = 0;
}

pyxy_result pyxy_config_default(pyxy_config *config, const pyxy_tables *tables, uint16_t width)
{
    if (config == NULL) {
        return PYXY_E_NULL;
    }
    config->tables = tables;
    config->min_area = 20;
    config->min_run = 2;
    config->frame_width = width;
    config->x0 = 0;
    config->x1 = width;
    config->y0 = 0;
    config->channels = PYXY_RGB;
    return PYXY_OK;
}

pyxy_result pyxy_begin(pyxy_state *state, const pyxy_config *config, pyxy_blob *out, size_t capacity)
{
    if (state == NULL) {
        return PYXY_E_NULL;
    }
    if (config == NULL || config->tables == NULL || (out == NULL && capacity > 0)) {
        return pyxy_fail(state, PYXY_E_NULL);
    }
    if (config->min_run < 1 || config->x0 >= config->x1 || config->x1 > config->frame_width ||
        (config->channels != PYXY_RGB && config->channels != PYXY_BGR) || !pyxy_tables_valid(config->tables)) {
        return pyxy_fail(state, PYXY_E_ARGUMENT);
    }
    if ((unsigned)(config->x1 - config->x0) > PYXY_MAX_WIDTH) {
        return pyxy_fail(state, PYXY_E_WIDTH);
    }
    state->config = *config;
    state->out = out;
    state->capacity = capacity;
    state->count = 0;
    state->dropped = 0;
    state->y = config->y0;
    state->stamp = 0;
    state->n_runs[0] = state->n_runs[1] = 0;
    state->prev_pos = 0;
    state->n_merged = 0;
    state->cur = 0;
    state->n_free = 0;
    state->n_fresh = 0;
    state->status = PYXY_RUNNING;
    return PYXY_OK;
}

pyxy_result pyxy_push_row(pyxy_state *state, const uint8_t *row)
{
    const pyxy_tables *tables;
    unsigned x, x1, start, last, min_run;
    pyxy_result result;

    if (state == NULL) {
        return PYXY_E_NULL;
    }
    if (state->status != PYXY_RUNNING) {
        return state->status < 0 ? (pyxy_result)state->status : PYXY_E_STATE;
    }
    if (row == NULL) {
        return pyxy_fail(state, PYXY_E_NULL);
    }
    if (state->y > 65535u) {
        return pyxy_fail(state, PYXY_E_HEIGHT);
    }
    tables = state->config.tables;
    x = state->config.x0;
    x1 = state->config.x1;
    min_run = state->config.min_run;
    start = x;
#if PYXY_ROW_CHUNK > 0
    {
        /*
         * A chunk of signatures at a time, read as 8-pixel words (runs
         * continue across chunks). A word XOR-ed with itself shifted by one
         * pixel is 0 where all 8 pixels continue the one before: most words
         * cost that one test, and in the others each boundary is found with
         * bit arithmetic instead of a test per pixel.
         */
        const pyxy_channels channels = (pyxy_channels)state->config.channels;
        const uint64_t low7 = UINT64_C(0x7f7f7f7f7f7f7f7f), high = UINT64_C(0x8080808080808080);
        uint8_t classes[(PYXY_ROW_CHUNK + 7) / 8 * 8];
        uint64_t carry = 0;
        unsigned base;
        last = 0;
        for (base = x; base < x1; base += PYXY_ROW_CHUNK) {
            const unsigned n = x1 - base < PYXY_ROW_CHUNK ? x1 - base : PYXY_ROW_CHUNK;
            const unsigned n_words = (n + 7) / 8;
            unsigned i;
            pyxy_classify_chunk(tables, channels, row + 3u * base, n, classes);
            for (i = n; i < 8 * n_words; ++i) {
                classes[i] = classes[n - 1]; /* no boundary in the padding */
            }
            if (base == x) {
                last = classes[0];
                carry = last; /* pixel x0 continues "itself" */
            }
            for (i = 0; i < n_words; ++i) {
                const uint64_t word = pyxy_load64(classes + 8 * i);
                const uint64_t changed = word ^ (word << 8 | carry);
                uint64_t flags;
                carry = word >> 56;
                if (changed == 0) {
                    continue;
                }
                /* The high bit of each byte that differs from the byte before it. */
                flags = (((changed & low7) + low7) | changed) & high;
                while (flags != 0) {
                    const uint64_t lowest = flags & (~flags + 1u);
                    /* lowest = 0x80 << 8k, and (1 << 8k) * 0x0001020304050607 has k in its top byte */
                    const unsigned k = (unsigned)(((lowest >> 7) * UINT64_C(0x0001020304050607)) >> 56);
                    const unsigned at = base + 8 * i + k;
                    if (last != 0 && at - start >= min_run) {
                        result = pyxy_add_run(state, start, at - 1, last);
                        if (result != PYXY_OK) {
                            return pyxy_fail(state, result);
                        }
                    }
                    start = at;
                    last = (unsigned)(word >> (8 * k)) & 0xffu;
                    flags ^= lowest;
                }
            }
        }
    }
#else
    {
        const unsigned ri = state->config.channels == PYXY_BGR ? 2u : 0u; /* where red and blue sit in a pixel */
        const unsigned bi = 2u - ri;
        const uint8_t *p = row + 3u * x;
        last = pyxy_signature_of(tables, p[ri], p[1], p[bi]);
        for (++x, p += 3; x < x1; ++x, p += 3) {
            unsigned sig = pyxy_signature_of(tables, p[ri], p[1], p[bi]);
            /* Signature changes are rare along a row of a real image: this branch predicts well. */
            if (sig != last) {
                if (last != 0 && x - start >= min_run) {
                    result = pyxy_add_run(state, start, x - 1, last);
                    if (result != PYXY_OK) {
                        return pyxy_fail(state, result);
                    }
                }
                start = x;
                last = sig;
            }
        }
    }
#endif
    if (last != 0 && x1 - start >= min_run) {
        result = pyxy_add_run(state, start, x1 - 1, last);
        if (result != PYXY_OK) {
            return pyxy_fail(state, result);
        }
    }
    pyxy_end_row(state);
    state->y++;
    return PYXY_OK;
}

pyxy_result pyxy_end(pyxy_state *state, size_t *count)
{
    if (count != NULL) {
        *count = 0;
    }
    if (state == NULL) {
        return PYXY_E_NULL;
    }
    if (state->status != PYXY_RUNNING) {
        return state->status < 0 ? (pyxy_result)state->status : PYXY_E_STATE;
    }
    pyxy_end_row(state); /* a closing row without runs finishes every open blob */
    state->status = PYXY_IDLE;
    if (count != NULL) {
        *count = state->count;
    }
    return state->dropped > 0 ? PYXY_DROPPED : PYXY_OK;
}

uint32_t pyxy_dropped(const pyxy_state *state)
{
    return state == NULL ? 0 : state->dropped;
}

pyxy_result pyxy_find_blobs(pyxy_state *state, const pyxy_config *config, const uint8_t *frame, size_t row_stride,
                            unsigned rows, pyxy_blob *out, size_t capacity, size_t *count)
{
    pyxy_result result;
    unsigned i;
    if (count != NULL) {
        *count = 0;
    }
    result = pyxy_begin(state, config, out, capacity);
    if (result != PYXY_OK) {
        return result;
    }
    if (frame == NULL && rows > 0) {
        return pyxy_fail(state, PYXY_E_NULL);
    }
    for (i = 0; i < rows; ++i) {
        result = pyxy_push_row(state, frame + ((size_t)config->y0 + i) * row_stride);
        if (result != PYXY_OK) {
            return result;
        }
    }
    return pyxy_end(state, count);
}

pyxy_result pyxy_check_build(unsigned abi_version, size_t sizeof_state, size_t sizeof_blob, unsigned max_width)
{
    if (abi_version != PYXY_ABI_VERSION || sizeof_state != sizeof(pyxy_state) || sizeof_blob != sizeof(pyxy_blob) ||
        max_width != PYXY_MAX_WIDTH) {
        return PYXY_E_BUILD;
    }
    return PYXY_OK;
}

unsigned pyxy_abi_version(void)
{
    return PYXY_ABI_VERSION;
}

size_t pyxy_sizeof_state(void)
{
    return sizeof(pyxy_state);
}

size_t pyxy_sizeof_config(void)
{
    return sizeof(pyxy_config);
}

size_t pyxy_config_offset(unsigned field)
{
    switch (field) {
    case PYXY_CONFIG_TABLES:
        return offsetof(pyxy_config, tables);
    case PYXY_CONFIG_MIN_AREA:
        return offsetof(pyxy_config, min_area);
    case PYXY_CONFIG_MIN_RUN:
        return offsetof(pyxy_config, min_run);
    case PYXY_CONFIG_FRAME_WIDTH:
        return offsetof(pyxy_config, frame_width);
    case PYXY_CONFIG_X0:
        return offsetof(pyxy_config, x0);
    case PYXY_CONFIG_X1:
        return offsetof(pyxy_config, x1);
    case PYXY_CONFIG_Y0:
        return offsetof(pyxy_config, y0);
    case PYXY_CONFIG_CHANNELS:
        return offsetof(pyxy_config, channels);
    default:
        return (size_t)-1;
    }
}

size_t pyxy_sizeof_blob(void)
{
    return sizeof(pyxy_blob);
}

size_t pyxy_blob_offset(unsigned field)
{
    switch (field) {
#if PYXY_MOMENTS
    case PYXY_FIELD_SUM_X:
        return offsetof(pyxy_blob, sum_x);
    case PYXY_FIELD_SUM_Y:
        return offsetof(pyxy_blob, sum_y);
    case PYXY_FIELD_SUM_XX:
        return offsetof(pyxy_blob, sum_xx);
    case PYXY_FIELD_SUM_YY:
        return offsetof(pyxy_blob, sum_yy);
    case PYXY_FIELD_SUM_XY:
        return offsetof(pyxy_blob, sum_xy);
#endif
    case PYXY_FIELD_AREA:
        return offsetof(pyxy_blob, area);
    case PYXY_FIELD_FIRST:
        return offsetof(pyxy_blob, first);
    case PYXY_FIELD_LEFT:
        return offsetof(pyxy_blob, left);
    case PYXY_FIELD_TOP:
        return offsetof(pyxy_blob, top);
    case PYXY_FIELD_RIGHT:
        return offsetof(pyxy_blob, right);
    case PYXY_FIELD_BOTTOM:
        return offsetof(pyxy_blob, bottom);
    case PYXY_FIELD_SIGNATURE:
        return offsetof(pyxy_blob, signature);
    case PYXY_FIELD_ANGLE:
        return offsetof(pyxy_blob, angle);
    default:
        return (size_t)-1;
    }
}

unsigned pyxy_max_width(void)
{
    return PYXY_MAX_WIDTH;
}

unsigned pyxy_max_runs(void)
{
    return PYXY_MAX_RUNS;
}

unsigned pyxy_max_open(void)
{
    return PYXY_MAX_OPEN;
}
