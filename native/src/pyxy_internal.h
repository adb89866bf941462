/*
 * pyxy_internal.h: what the pyxy C sources share and users do not call.
 *
 * The per-pixel classification lives here as a static inline function so
 * that the row loop of pyxy_blobs.c inlines it (PYXY_ROW_CHUNK = 0).
 */
#ifndef PYXY_INTERNAL_H
#define PYXY_INTERNAL_H

#include "pyxy.h"

/* OpenCV's fixed-point division tables; see pyxy_color.c. */
extern const int32_t pyxy_s_div[256];
extern const int32_t pyxy_h_div[256];

/* Whether `tables` can be used: count <= PYXY_MAX_SIGNATURES, slots 1..7 strictly increasing. */
int pyxy_tables_valid(const pyxy_tables *tables);

#if PYXY_ROW_CHUNK > 0
/*
 * Signatures of n (1..PYXY_ROW_CHUNK) packed pixels into out[0..n), in
 * vectorisable passes (pyxy_color.c); `tables` must be valid.
 */
void pyxy_classify_chunk(const pyxy_tables *tables, pyxy_channels channels, const uint8_t *pixels, unsigned n,
                         uint8_t *out);
#endif

/* HSV_FULL saturation from v = max and d = max - min. */
static inline unsigned pyxy_saturation(unsigned v, unsigned d)
{
    return ((uint32_t)d * (uint32_t)pyxy_s_div[v] + 2048u) >> 12;
}

/* HSV_FULL hue; see pyxy_color.c for the unsigned form of OpenCV's floor. */
static inline unsigned pyxy_hue(unsigned r, unsigned g, unsigned b, unsigned v, unsigned d)
{
    int32_t numerator;
    if (v == r) {
        numerator = (int32_t)g - (int32_t)b;
    } else if (v == g) {
        numerator = (int32_t)b - (int32_t)r + 2 * (int32_t)d;
    } else {
        numerator = (int32_t)r - (int32_t)g + 4 * (int32_t)d;
    }
    /* numerator * H_DIV[d] >= -d * H_DIV[d] > -2^18, so adding 256 << 12 makes it positive. */
    return ((uint32_t)(numerator * pyxy_h_div[d] + (int32_t)2048 + (int32_t)1048576) >> 12) & 255u;
}

/*
 * The signature 0..7 of an RGB pixel: the slot of the first box that holds
 * its levels. Saturation and value are tested first, so the hue is computed
 * only for a pixel that some box accepts on both (most pixels of a frame
 * belong to no signature).
 */
static inline unsigned pyxy_signature_of(const pyxy_tables *tables, unsigned r, unsigned g, unsigned b)
{
    const pyxy_box *box = tables->boxes;
    const pyxy_box *const end = box + tables->count;
    unsigned v = r > g ? r : g;
    unsigned m = r < g ? r : g;
    unsigned d, s, h = 256; /* 256: not computed yet */
    if (b > v) {
        v = b;
    }
    if (b < m) {
        m = b;
    }
    d = v - m;
    s = pyxy_saturation(v, d);
    for (; box < end; ++box) {
        if ((uint8_t)(s - box->sat_min) <= box->sat_span && (uint8_t)(v - box->val_min) <= box->val_span) {
            if (h > 255) {
                h = pyxy_hue(r, g, b, v, d);
            }
            if ((uint8_t)(h - box->hue_min) <= box->hue_span) {
                return box->slot;
            }
        }
    }
    return 0;
}

/*
 * Whether blob a is reported before blob b: area descending, then
 * signature, top, left, and the first pixel's raster index (unique, so the
 * order is total). pyxy._kernels.select._before is the same function.
 */
static inline int pyxy_blob_before(const pyxy_blob *a, const pyxy_blob *b)
{
    if (a->area != b->area) {
        return a->area > b->area;
    }
    if (a->signature != b->signature) {
        return a->signature < b->signature;
    }
    if (a->top != b->top) {
        return a->top < b->top;
    }
    if (a->left != b->left) {
        return a->left < b->left;
    }
    return a->first < b->first;
}

#endif /* PYXY_INTERNAL_H */
