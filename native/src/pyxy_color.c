/*
 * pyxy_color.c: exact OpenCV HSV_FULL in integer arithmetic, and classification by signature boxes.
 *
 * OpenCV's 8-bit RGB -> HSV_FULL is fixed-point arithmetic with 12-bit
 * division tables (pyxy.color.S_DIV and H_DIV), reproduced here exactly
 * (the Python tests check all 2^24 colours against cv2.cvtColor):
 *
 *   v = max(r, g, b), d = v - min(r, g, b)
 *   s = (d * S_DIV[v] + 2048) >> 12
 *   hue numerator: g - b when v == r, else b - r + 2d when v == g, else r - g + 4d
 *   h = (numerator * H_DIV[d] + 2048) >> 12, plus 256 when negative, 256 wraps to 0
 *
 * Right shifts of negative numbers are implementation-defined in C, so the
 * hue is computed with 256 << 12 added first (the numerator times H_DIV is
 * always above -(256 << 12)) and 256 taken off again: the same floor, in
 * unsigned arithmetic.
 *
 * Classification by boxes: a pixel's signature is the slot of the first box
 * (lowest slot first) with (uint8_t)(h - hue_min) <= hue_span, and the same
 * for s and v. One pixel at a time (pyxy_signature_of) it tests saturation
 * and value before it computes the hue; with PYXY_ROW_CHUNK > 0 a chunk of
 * pixels goes through pyxy_classify_chunk's passes instead:
 *
 *   pixels --levels: v, d = v - min, hue numerator (no lookup, no branch)-->
 *   --s = (d * S_DIV[v] + 2048) >> 12, h likewise (two lookups a pixel)-->
 *   --one loop per box, highest slot first, each overwriting the pixels it
 *     holds (so the lowest slot wins)--> signatures
 *
 * Each loop is a straight pass over small arrays, which a compiler turns
 * into vector code; only the lookups stay scalar.
 */
#include <string.h>

#include "pyxy_internal.h"

/* S_DIV[i] = round(255 * 4096 / i), S_DIV[0] = 0 (OpenCV's sdiv_table). */
const int32_t pyxy_s_div[256] = {
    0, 1044480, 522240, 348160, 261120, 208896, 174080, 149211,
    130560, 116053, 104448, 94953, 87040, 80345, 74606, 69632,
    65280, 61440, 58027, 54973, 52224, 49737, 47476, 45412,
    43520, 41779, 40172, 38684, 37303, 36017, 34816, 33693,
    32640, 31651, 30720, 29842, 29013, 28229, 27486, 26782,
    26112, 25475, 24869, 24290, 23738, 23211, 22706, 22223,
    21760, 21316, 20890, 20480, 20086, 19707, 19342, 18991,
    18651, 18324, 18008, 17703, 17408, 17123, 16846, 16579,
    16320, 16069, 15825, 15589, 15360, 15137, 14921, 14711,
    14507, 14308, 14115, 13926, 13743, 13565, 13391, 13221,
    13056, 12895, 12738, 12584, 12434, 12288, 12145, 12006,
    11869, 11736, 11605, 11478, 11353, 11231, 11111, 10995,
    10880, 10768, 10658, 10550, 10445, 10341, 10240, 10141,
    10043, 9947, 9854, 9761, 9671, 9582, 9495, 9410,
    9326, 9243, 9162, 9082, 9004, 8927, 8852, 8777,
    8704, 8632, 8561, 8492, 8423, 8356, 8290, 8224,
    8160, 8097, 8034, 7973, 7913, 7853, 7795, 7737,
    7680, 7624, 7569, 7514, 7461, 7408, 7355, 7304,
    7253, 7203, 7154, 7105, 7057, 7010, 6963, 6917,
    6872, 6827, 6782, 6739, 6695, 6653, 6611, 6569,
    6528, 6487, 6447, 6408, 6369, 6330, 6292, 6254,
    6217, 6180, 6144, 6108, 6073, 6037, 6003, 5968,
    5935, 5901, 5868, 5835, 5803, 5771, 5739, 5708,
    5677, 5646, 5615, 5585, 5556, 5526, 5497, 5468,
    5440, 5412, 5384, 5356, 5329, 5302, 5275, 5249,
    5222, 5196, 5171, 5145, 5120, 5095, 5070, 5046,
    5022, 4998, 4974, 4950, 4927, 4904, 4881, 4858,
    4836, 4813, 4791, 4769, 4748, 4726, 4705, 4684,
    4663, 4642, 4622, 4601, 4581, 4561, 4541, 4522,
    4502, 4483, 4464, 4445, 4426, 4407, 4389, 4370,
    4352, 4334, 4316, 4298, 4281, 4263, 4246, 4229,
    4212, 4195, 4178, 4161, 4145, 4128, 4112, 4096,
};

/* H_DIV[i] = round(256 * 4096 / (6 i)), H_DIV[0] = 0 (OpenCV's hdiv_table for HSV_FULL). */
const int32_t pyxy_h_div[256] = {
    0, 174763, 87381, 58254, 43691, 34953, 29127, 24966,
    21845, 19418, 17476, 15888, 14564, 13443, 12483, 11651,
    10923, 10280, 9709, 9198, 8738, 8322, 7944, 7598,
    7282, 6991, 6722, 6473, 6242, 6026, 5825, 5638,
    5461, 5296, 5140, 4993, 4855, 4723, 4599, 4481,
    4369, 4263, 4161, 4064, 3972, 3884, 3799, 3718,
    3641, 3567, 3495, 3427, 3361, 3297, 3236, 3178,
    3121, 3066, 3013, 2962, 2913, 2865, 2819, 2774,
    2731, 2689, 2648, 2608, 2570, 2533, 2497, 2461,
    2427, 2394, 2362, 2330, 2300, 2270, 2241, 2212,
    2185, 2158, 2131, 2106, 2081, 2056, 2032, 2009,
    1986, 1964, 1942, 1920, 1900, 1879, 1859, 1840,
    1820, 1802, 1783, 1765, 1748, 1730, 1713, 1697,
    1680, 1664, 1649, 1633, 1618, 1603, 1589, 1574,
    1560, 1547, 1533, 1520, 1507, 1494, 1481, 1469,
    1456, 1444, 1432, 1421, 1409, 1398, 1387, 1376,
    1365, 1355, 1344, 1334, 1324, 1314, 1304, 1295,
    1285, 1276, 1266, 1257, 1248, 1239, 1231, 1222,
    1214, 1205, 1197, 1189, 1181, 1173, 1165, 1157,
    1150, 1142, 1135, 1128, 1120, 1113, 1106, 1099,
    1092, 1085, 1079, 1072, 1066, 1059, 1053, 1046,
    1040, 1034, 1028, 1022, 1016, 1010, 1004, 999,
    993, 987, 982, 976, 971, 966, 960, 955,
    950, 945, 940, 935, 930, 925, 920, 915,
    910, 906, 901, 896, 892, 887, 883, 878,
    874, 869, 865, 861, 857, 853, 848, 844,
    840, 836, 832, 828, 824, 820, 817, 813,
    809, 805, 802, 798, 794, 791, 787, 784,
    780, 777, 773, 770, 767, 763, 760, 757,
    753, 750, 747, 744, 741, 737, 734, 731,
    728, 725, 722, 719, 716, 713, 710, 708,
    705, 702, 699, 696, 694, 691, 688, 685,
};

int pyxy_tables_valid(const pyxy_tables *tables)
{
    unsigned k, last = 0;
    if (tables->count > PYXY_MAX_SIGNATURES) {
        return 0;
    }
    for (k = 0; k < tables->count; ++k) {
        const unsigned slot = tables->boxes[k].slot;
        if (slot <= last || slot > PYXY_MAX_SIGNATURES) {
            return 0;
        }
        last = slot;
    }
    return 1;
}

pyxy_result pyxy_tables_clear(pyxy_tables *tables)
{
    if (tables == NULL) {
        return PYXY_E_NULL;
    }
    memset(tables, 0, sizeof *tables);
    return PYXY_OK;
}

pyxy_result pyxy_tables_add(pyxy_tables *tables, unsigned slot, const pyxy_signature *sig)
{
    unsigned k, n;
    pyxy_box box;
    if (tables == NULL || sig == NULL) {
        return PYXY_E_NULL;
    }
    if (slot < 1 || slot > PYXY_MAX_SIGNATURES || !pyxy_tables_valid(tables)) {
        return PYXY_E_ARGUMENT;
    }
    /* Take out the slot's old box, if any. */
    for (k = n = 0; k < tables->count; ++k) {
        if (tables->boxes[k].slot != slot) {
            tables->boxes[n++] = tables->boxes[k];
        }
    }
    tables->count = (uint8_t)n;
    if (sig->sat_min > sig->sat_max || sig->val_min > sig->val_max) {
        return PYXY_OK; /* an empty box accepts nothing */
    }
    box.slot = (uint8_t)slot;
    box.hue_min = sig->hue_min;
    box.hue_span = (uint8_t)(sig->hue_max - sig->hue_min);
    box.sat_min = sig->sat_min;
    box.sat_span = (uint8_t)(sig->sat_max - sig->sat_min);
    box.val_min = sig->val_min;
    box.val_span = (uint8_t)(sig->val_max - sig->val_min);
    /* Insert it in slot order. */
    for (k = n; k > 0 && tables->boxes[k - 1].slot > slot; --k) {
        tables->boxes[k] = tables->boxes[k - 1];
    }
    tables->boxes[k] = box;
    tables->count = (uint8_t)(n + 1);
    return PYXY_OK;
}

size_t pyxy_sizeof_tables(void)
{
    return sizeof(pyxy_tables);
}

#if PYXY_ROW_CHUNK > 0
/*
 * Pass 1 for one pixel: v, d and the hue numerator, with selects only (no
 * branch, no lookup). A macro, so that each channel order gets a loop with
 * constant offsets, which the compiler vectorises.
 */
#define PYXY_LEVELS(R, G, B)                                                     \
    do {                                                                         \
        const uint8_t r = (R), g = (G), b = (B);                                 \
        const uint8_t hi = r > g ? r : g, lo = r < g ? r : g;                    \
        const uint8_t v = b > hi ? b : hi, m = b < lo ? b : lo;                  \
        const int16_t d = (int16_t)(v - m);                                      \
        const int16_t from_r = (int16_t)(g - b);                                 \
        const int16_t from_g = (int16_t)(b - r + 2 * d);                         \
        const int16_t from_b = (int16_t)(r - g + 4 * d);                         \
        v_out[x] = v;                                                            \
        d_out[x] = (uint8_t)d;                                                   \
        t_out[x] = v == r ? from_r : (v == g ? from_g : from_b);                 \
    } while (0)

static void pyxy_chunk_levels_rgb(const uint8_t *restrict p, unsigned n, uint8_t *restrict v_out,
                                  uint8_t *restrict d_out, int16_t *restrict t_out)
{
    size_t x;
    for (x = 0; x < n; ++x) {
        PYXY_LEVELS(p[3 * x], p[3 * x + 1], p[3 * x + 2]);
    }
}

static void pyxy_chunk_levels_bgr(const uint8_t *restrict p, unsigned n, uint8_t *restrict v_out,
                                  uint8_t *restrict d_out, int16_t *restrict t_out)
{
    size_t x;
    for (x = 0; x < n; ++x) {
        PYXY_LEVELS(p[3 * x + 2], p[3 * x + 1], p[3 * x]);
    }
}

void pyxy_classify_chunk(const pyxy_tables *tables, pyxy_channels channels, const uint8_t *pixels, unsigned n,
                         uint8_t *out)
{
    uint8_t v[PYXY_ROW_CHUNK], d[PYXY_ROW_CHUNK], s[PYXY_ROW_CHUNK], h[PYXY_ROW_CHUNK];
    int16_t t[PYXY_ROW_CHUNK];
    size_t x;
    unsigned k;
    if (channels == PYXY_BGR) {
        pyxy_chunk_levels_bgr(pixels, n, v, d, t);
    } else {
        pyxy_chunk_levels_rgb(pixels, n, v, d, t);
    }
    /* Pass 2: saturation and hue, with OpenCV's division tables (the hue as in pyxy_hue). */
    for (x = 0; x < n; ++x) {
        s[x] = (uint8_t)(((uint32_t)d[x] * (uint32_t)pyxy_s_div[v[x]] + 2048u) >> 12);
        h[x] = (uint8_t)((uint32_t)((int32_t)t[x] * pyxy_h_div[d[x]] + (int32_t)(2048 + 1048576)) >> 12);
    }
    /* Pass 3: the boxes, highest slot first, each overwriting the pixels it holds. */
    memset(out, 0, n);
    for (k = tables->count; k-- > 0;) {
        const pyxy_box box = tables->boxes[k];
        for (x = 0; x < n; ++x) {
            const uint8_t cur = out[x];
            const int inside = ((uint8_t)(h[x] - box.hue_min) <= box.hue_span) &
                               ((uint8_t)(s[x] - box.sat_min) <= box.sat_span) &
                               ((uint8_t)(v[x] - box.val_min) <= box.val_span);
            out[x] = inside ? box.slot : cur;
        }
    }
}
#endif

void pyxy_hsv(uint8_t r, uint8_t g, uint8_t b, uint8_t hsv[3])
{
    unsigned v = r > g ? r : g;
    unsigned m = r < g ? r : g;
    unsigned d;
    if (b > v) {
        v = b;
    }
    if (b < m) {
        m = b;
    }
    d = v - m;
    hsv[0] = (uint8_t)pyxy_hue(r, g, b, v, d);
    hsv[1] = (uint8_t)pyxy_saturation(v, d);
    hsv[2] = (uint8_t)v;
}

unsigned pyxy_classify(const pyxy_tables *tables, pyxy_channels channels, uint8_t c0, uint8_t c1, uint8_t c2)
{
    if (tables == NULL || !pyxy_tables_valid(tables)) {
        return 0;
    }
    return channels == PYXY_BGR ? pyxy_signature_of(tables, c2, c1, c0) : pyxy_signature_of(tables, c0, c1, c2);
}

pyxy_result pyxy_hsv_row(const uint8_t *pixels, size_t n, pyxy_channels channels, uint8_t *out)
{
    size_t i;
    if ((pixels == NULL || out == NULL) && n > 0) {
        return PYXY_E_NULL;
    }
    for (i = 0; i < n; ++i, pixels += 3, out += 3) {
        if (channels == PYXY_BGR) {
            pyxy_hsv(pixels[2], pixels[1], pixels[0], out);
        } else {
            pyxy_hsv(pixels[0], pixels[1], pixels[2], out);
        }
    }
    return PYXY_OK;
}

pyxy_result pyxy_classify_row(const pyxy_tables *tables, pyxy_channels channels, const uint8_t *pixels, size_t n,
                              uint8_t *out)
{
    size_t i;
    if (tables == NULL || ((pixels == NULL || out == NULL) && n > 0)) {
        return PYXY_E_NULL;
    }
    if (!pyxy_tables_valid(tables) || (channels != PYXY_RGB && channels != PYXY_BGR)) {
        return PYXY_E_ARGUMENT;
    }
#if PYXY_ROW_CHUNK > 0
    for (i = 0; i < n; i += PYXY_ROW_CHUNK) {
        const unsigned m = (unsigned)(n - i < PYXY_ROW_CHUNK ? n - i : PYXY_ROW_CHUNK);
        pyxy_classify_chunk(tables, channels, pixels + 3 * i, m, out + i);
    }
#else
    for (i = 0; i < n; ++i, pixels += 3) {
        out[i] = (uint8_t)(channels == PYXY_BGR ? pyxy_signature_of(tables, pixels[2], pixels[1], pixels[0])
                                                : pyxy_signature_of(tables, pixels[0], pixels[1], pixels[2]));
    }
#endif
    return PYXY_OK;
}
