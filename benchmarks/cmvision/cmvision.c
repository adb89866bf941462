/*
 * A CMVision-style colour blob finder, the peer of benchmarks/bench_pipeline.py.
 *
 * Written for pyxy from the algorithm published in J. Bruce, T. Balch and
 * M. Veloso, "Fast and inexpensive color image segmentation for interactive
 * robots", IROS 2000 (no code of the CMVision distribution is used):
 *
 *   1. classify: class bits = T0[c0] & T1[c1] & T2[c2], three 256-entry
 *      uint32 tables, one bit per colour class, one AND per channel;
 *   2. run-length encode every row: maximal runs of equal class, background
 *      (class 0) included, so the runs of a row tile it from 0 to width;
 *   3. connect: union-find over the runs; a run is joined with every run of
 *      the same (non-background) class on the row above that shares at least
 *      one column with it (4-connectivity); the root of a set is its lowest
 *      run index, i.e. its first run in raster order;
 *   4. extract regions: one linear pass gives each set a region and sums its
 *      area, bounding box and centroid sums;
 *   5. keep the regions with area >= min_area, sorted by area, largest first.
 *
 * A pixel accepted by several classes belongs to the lowest one (Pixy's
 * rule): the classified bits are reduced to their lowest set bit before run
 * encoding. CMVision runs on whatever bits the tables give; with classes
 * that cannot overlap (the benchmark's signatures) the two agree.
 *
 * No allocation: the caller owns every buffer. Build:
 *   cc -O3 -shared -fPIC -o libcmvision.so cmvision.c
 */

#include <stddef.h>
#include <stdint.h>

#define CMV_ERR_ARGS (-1)
#define CMV_ERR_RUNS (-2)    /* the runs buffer is too small */
#define CMV_ERR_REGIONS (-3) /* the regions buffer is too small */

typedef struct {
    int16_t x, y, width, pad; /* first column, row, length in pixels */
    uint32_t color;           /* class bit (0: background) */
    int32_t parent;           /* union-find parent; after extraction ~region */
} cmv_run;

typedef struct {
    int32_t color;            /* class number, 1 + index of the class bit */
    int32_t area;             /* pixels */
    int32_t x1, y1, x2, y2;   /* bounding box, inclusive */
    int64_t sum_x, sum_y;     /* sums of the pixels' columns and rows */
} cmv_region;

int cmv_run_size(void) { return (int)sizeof(cmv_run); }
int cmv_region_size(void) { return (int)sizeof(cmv_region); }

/* Root of run i's set, halving the path on the way. */
static inline int32_t find_root(cmv_run *runs, int32_t i) {
    while (runs[i].parent != i) {
        int32_t p = runs[i].parent;
        runs[i].parent = runs[p].parent;
        i = p;
    }
    return i;
}

/* Classify and run-length encode rows 0..height-1; row_start[y] = first run of row y. */
static int32_t encode_runs(const uint8_t *img, int width, int height, ptrdiff_t stride,
                           const uint32_t *t0, const uint32_t *t1, const uint32_t *t2,
                           cmv_run *runs, int32_t max_runs, int32_t *row_start) {
    int32_t n = 0;
    for (int y = 0; y < height; y++) {
        const uint8_t *p = img + (ptrdiff_t)y * stride;
        row_start[y] = n;
        /* A row has at most `width` runs: check once per row, not per run. */
        if (max_runs - n < width) return CMV_ERR_RUNS;
        uint32_t cur = t0[p[0]] & t1[p[1]] & t2[p[2]];
        cur &= -cur;
        int start = 0;
        for (int x = 1; x < width; x++) {
            const uint8_t *q = p + 3 * x;
            uint32_t m = t0[q[0]] & t1[q[1]] & t2[q[2]];
            m &= -m;
            if (m != cur) {
                cmv_run *r = &runs[n];
                r->x = (int16_t)start; r->y = (int16_t)y; r->width = (int16_t)(x - start); r->pad = 0;
                r->color = cur; r->parent = n;
                n++;
                cur = m;
                start = x;
            }
        }
        cmv_run *r = &runs[n];
        r->x = (int16_t)start; r->y = (int16_t)y; r->width = (int16_t)(width - start); r->pad = 0;
        r->color = cur; r->parent = n;
        n++;
    }
    row_start[height] = n;
    return n;
}

/* Union the same-class runs of adjacent rows that share a column. */
static void connect_runs(cmv_run *runs, const int32_t *row_start, int height) {
    for (int y = 1; y < height; y++) {
        int32_t i = row_start[y - 1], i_end = row_start[y];
        int32_t j = row_start[y], j_end = row_start[y + 1];
        /* Both rows are tiled by their runs, so runs i and j always share a
         * column here; advance the one that ends first, both when they end
         * together (the next two would only touch diagonally). */
        while (i < i_end && j < j_end) {
            const cmv_run *a = &runs[i], *b = &runs[j];
            if (a->color == b->color && a->color != 0) {
                int32_t ra = find_root(runs, i), rb = find_root(runs, j);
                if (ra < rb) runs[rb].parent = ra;
                else if (rb < ra) runs[ra].parent = rb;
            }
            int ea = a->x + a->width, eb = b->x + b->width;
            if (ea <= eb) i++;
            if (eb <= ea) j++;
        }
    }
}

/* One region per set: a root (parent == itself) opens one; every other run's
 * parent has a lower index, already labelled ~region. */
static int32_t extract_regions(cmv_run *runs, int32_t n, cmv_region *regions, int32_t max_regions) {
    int32_t nreg = 0;
    for (int32_t i = 0; i < n; i++) {
        cmv_run *r = &runs[i];
        if (r->color == 0) continue;
        int32_t p = r->parent, k;
        cmv_region *g;
        int x1 = r->x, x2 = r->x + r->width - 1, w = r->width;
        if (p == i) {
            if (nreg >= max_regions) return CMV_ERR_REGIONS;
            k = nreg++;
            g = &regions[k];
            g->color = __builtin_ctz(r->color) + 1;
            g->area = 0;
            g->x1 = x1; g->x2 = x2; g->y1 = r->y; g->y2 = r->y;
            g->sum_x = 0; g->sum_y = 0;
        } else {
            k = ~runs[p].parent;
            g = &regions[k];
            if (x1 < g->x1) g->x1 = x1;
            if (x2 > g->x2) g->x2 = x2;
            g->y2 = r->y; /* runs come in raster order */
        }
        r->parent = ~k;
        g->area += w;
        g->sum_x += (int64_t)w * (x1 + x2) / 2; /* w * (x1 + x2) is even */
        g->sum_y += (int64_t)w * r->y;
    }
    return nreg;
}

/* Larger area first; ties by class, top, left (a total order on distinct regions). */
static inline int before(const cmv_region *a, const cmv_region *b) {
    if (a->area != b->area) return a->area > b->area;
    if (a->color != b->color) return a->color < b->color;
    if (a->y1 != b->y1) return a->y1 < b->y1;
    return a->x1 < b->x1;
}

static void sift_down(cmv_region *g, int32_t root, int32_t n) {
    for (;;) {
        int32_t child = 2 * root + 1;
        if (child >= n) return;
        /* a heap with the last region in sort order at its top */
        if (child + 1 < n && before(&g[child], &g[child + 1])) child++;
        if (!before(&g[root], &g[child])) return;
        cmv_region t = g[root]; g[root] = g[child]; g[child] = t;
        root = child;
    }
}

/* In-place heap sort (no allocation, unlike qsort). */
static void sort_regions(cmv_region *g, int32_t n) {
    for (int32_t i = n / 2 - 1; i >= 0; i--) sift_down(g, i, n);
    for (int32_t end = n - 1; end > 0; end--) {
        cmv_region t = g[0]; g[0] = g[end]; g[end] = t;
        sift_down(g, 0, end);
    }
}

/*
 * Find the regions of one frame.
 *
 * img: height rows of width pixels, 3 bytes each (channels c0 c1 c2), rows
 * `stride` bytes apart. runs: max_runs entries; row_start: height + 1
 * entries; regions: max_regions entries. Returns the number of regions kept
 * (area >= min_area, sorted, at the front of `regions`), or a negative
 * CMV_ERR_* code.
 */
int cmv_find_regions(const uint8_t *img, int width, int height, ptrdiff_t stride,
                     const uint32_t *t0, const uint32_t *t1, const uint32_t *t2,
                     cmv_run *runs, int32_t max_runs, int32_t *row_start,
                     cmv_region *regions, int32_t max_regions, int32_t min_area) {
    if (width < 1 || height < 1 || width > 32767 || height > 32767 || stride < 3 * (ptrdiff_t)width)
        return CMV_ERR_ARGS;
    int32_t n = encode_runs(img, width, height, stride, t0, t1, t2, runs, max_runs, row_start);
    if (n < 0) return n;
    connect_runs(runs, row_start, height);
    int32_t nreg = extract_regions(runs, n, regions, max_regions);
    if (nreg < 0) return nreg;
    int32_t kept = 0;
    for (int32_t k = 0; k < nreg; k++)
        if (regions[k].area >= min_area) regions[kept++] = regions[k];
    sort_regions(regions, kept);
    return kept;
}
