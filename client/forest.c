/* client/forest.c: tree's forest of objects in print order (see forest.h).
 *
 * forest_sort sorts the nodes by name, finds each parent by binary search, threads every node
 * into its parent's list of children (first child, next sibling; ascending, since the lists are
 * built from the last name down), and walks the lists in pre-order from the roots: popping a
 * node pushes its next sibling, then its first child, so the child's subtree comes first. The
 * nodes no root reaches are on a cycle; each walk from one of them is cut where it comes back. */
#include "forest.h"

#include <stdlib.h>
#include <string.h>

#define FOREST_MIN_CAP 64
#define NONE           SIZE_MAX

void forest_init(struct forest *f)
{
    memset(f, 0, sizeof *f);
}

void forest_clear(struct forest *f)
{
    f->n = 0;
}

void forest_close(struct forest *f)
{
    free(f->nodes);
    forest_init(f);
}

int forest_add(struct forest *f, const struct msg_frame_entry *e)
{
    if (e->name_len == 0 || e->name_len > MSG_NAME_MAX || e->parent_len > MSG_NAME_MAX)
        return 0; /* msg_parse_reply passes valid names only: nothing to add */
    if (f->n == f->cap) {
        size_t cap = f->cap ? f->cap * 2 : FOREST_MIN_CAP;
        struct forest_node *nodes = realloc(f->nodes, cap * sizeof *nodes);
        if (!nodes)
            return -1;
        f->nodes = nodes;
        f->cap = cap;
    }
    struct forest_node *n = &f->nodes[f->n++];
    memset(n, 0, sizeof *n);
    memcpy(n->name, e->name, e->name_len);
    if (e->parent == MSG_PARENT_NAME)
        memcpy(n->parent, e->parent_name, e->parent_len);
    n->q = e->q;
    n->p = e->has_p ? e->p : (vec3){0, 0, 0};
    return 0;
}

static int by_name(const void *a, const void *b)
{
    return strcmp(((const struct forest_node *)a)->name, ((const struct forest_node *)b)->name);
}

/* Index of name among n nodes sorted by name, or NONE. */
static size_t find(const struct forest_node *v, size_t n, const char *name)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        int c = strcmp(v[mid].name, name);
        if (c == 0)
            return mid;
        if (c < 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    return NONE;
}

/* Drops every node whose name equals the one before it (the nodes are sorted); the new count. */
static size_t dedupe(struct forest_node *v, size_t n)
{
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        if (k == 0 || strcmp(v[k - 1].name, v[i].name) != 0)
            v[k++] = v[i];
    }
    return k;
}

/* The scratch of one sort: parent, first child and next sibling of each node, the walk's stack
 * (every node is pushed once as a child or a sibling, plus once per walk as its root: 2n), what
 * is printed already, and the nodes in print order. */
struct walk {
    size_t *parent, *first, *next;
    struct walk_item {
        size_t i;
        uint32_t depth;
    } * stack;
    size_t top;
    bool *seen;
    struct forest_node *out;
    size_t k;
};

static bool walk_alloc(struct walk *w, size_t n)
{
    memset(w, 0, sizeof *w);
    w->parent = malloc(3 * n * sizeof *w->parent);
    w->stack = malloc(2 * n * sizeof *w->stack);
    w->seen = calloc(n, sizeof *w->seen);
    w->out = malloc(n * sizeof *w->out);
    if (w->parent) {
        w->first = w->parent + n;
        w->next = w->parent + 2 * n;
    }
    return w->parent && w->stack && w->seen && w->out;
}

static void walk_free(struct walk *w)
{
    free(w->parent);
    free(w->stack);
    free(w->seen);
    free(w->out);
}

static void push(struct walk *w, size_t i, uint32_t depth)
{
    if (i != NONE)
        w->stack[w->top++] = (struct walk_item){i, depth};
}

/* Prints (into w->out) the subtree of root in pre-order; a node printed already (where a cycle
 * comes back) is skipped with its subtree, its later siblings are not. */
static void walk_from(struct walk *w, const struct forest_node *v, size_t root)
{
    w->stack[w->top++] = (struct walk_item){root, 0};
    while (w->top > 0) {
        struct walk_item it = w->stack[--w->top];
        if (it.i != root || it.depth > 0) /* the root's siblings belong to another walk */
            push(w, w->next[it.i], it.depth);
        if (w->seen[it.i])
            continue;
        w->seen[it.i] = true;
        struct forest_node *o = &w->out[w->k++];
        *o = v[it.i];
        o->depth = it.depth;
        o->orphan = it.depth == 0 && o->parent[0] != '\0';
        push(w, w->first[it.i], it.depth + 1);
    }
}

int forest_sort(struct forest *f)
{
    if (f->n == 0)
        return 0;
    qsort(f->nodes, f->n, sizeof *f->nodes, by_name);
    size_t n = f->n = dedupe(f->nodes, f->n);
    struct walk w;
    if (!walk_alloc(&w, n)) {
        walk_free(&w);
        return -1;
    }
    for (size_t i = 0; i < n; i++) {
        w.parent[i] = f->nodes[i].parent[0] ? find(f->nodes, n, f->nodes[i].parent) : NONE;
        w.first[i] = w.next[i] = NONE;
    }
    for (size_t i = n; i-- > 0;) { /* from the last name down: each list comes out ascending */
        size_t p = w.parent[i];
        if (p != NONE && p != i) {
            w.next[i] = w.first[p];
            w.first[p] = i;
        }
    }
    for (size_t i = 0; i < n; i++) { /* the roots: no parent, or one not in the forest */
        if (w.parent[i] == NONE || w.parent[i] == i)
            walk_from(&w, f->nodes, i);
    }
    for (size_t i = 0; i < n; i++) { /* what no root reached: cycles */
        if (!w.seen[i])
            walk_from(&w, f->nodes, i);
    }
    memcpy(f->nodes, w.out, n * sizeof *f->nodes);
    walk_free(&w);
    return 0;
}
