/* daemon/sub.c: subscriber and group indexes, expiry order, glob matching (see sub.h). */
#include "sub.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <uv.h>

#define SUB_BUCKETS_MIN 16

/* ---- Lifecycle ------------------------------------------------------------------------ */

int sub_table_init(struct sub_table *t, uint32_t max_subscribers)
{
    memset(t, 0, sizeof *t);
    queue_init(&t->group_list);
    queue_init(&t->expiry);
    queue_init(&t->held);
    if (max_subscribers == 0)
        return UV_EINVAL;
    int rc = htab_init(&t->subs, SUB_BUCKETS_MIN);
    if (rc == 0 && (rc = htab_init(&t->groups, SUB_BUCKETS_MIN)) != 0)
        htab_close(&t->subs);
    if (rc != 0)
        return rc;
    t->max_subscribers = max_subscribers;
    return 0;
}

void sub_table_close(struct sub_table *t)
{
    if (t == NULL || t->subs.size[0] == 0)
        return;
    while (!queue_empty(&t->expiry))
        sub_unsubscribe(t, queue_data(queue_head(&t->expiry), struct subscriber, expiry));
    while (!queue_empty(&t->held))
        sub_unsubscribe(t, queue_data(queue_head(&t->held), struct subscriber, expiry));
    for (struct subscriber *s = t->free_subs, *n; s != NULL; s = n) {
        n = (struct subscriber *)(void *)s->node.next;
        free(s);
    }
    for (struct sub_group *g = t->free_groups, *n; g != NULL; g = n) {
        n = (struct sub_group *)(void *)g->node.next;
        free(g);
    }
    free(t->pending);
    htab_close(&t->subs);
    htab_close(&t->groups);
    memset(t, 0, sizeof *t);
    queue_init(&t->group_list);
    queue_init(&t->expiry);
    queue_init(&t->held);
}

/* ---- Subscribers by address ---------------------------------------------------------- */

static bool addr_equal(const struct htab_node *n, const void *key)
{
    return netaddr_equal(&htab_data(n, struct subscriber, node)->addr, key);
}

static uint64_t addr_hash(const struct sub_table *t, const struct netaddr *a)
{
    return htab_hash(&t->subs, a->key.b, sizeof a->key.b);
}

struct subscriber *sub_find(const struct sub_table *t, const struct netaddr *a)
{
    struct htab_node *n = htab_find(&t->subs, addr_hash(t, a), addr_equal, a);
    return n ? htab_data(n, struct subscriber, node) : NULL;
}

/* ---- Groups -------------------------------------------------------------------------- */

static int glob_cmp(const void *a, const void *b)
{
    return strcmp(((const struct msg_glob *)a)->text, ((const struct msg_glob *)b)->text);
}

/* The canonical form of a filter: globs sorted, duplicates dropped. Returns the count. */
static size_t normalize(const struct msg_glob *in, size_t n, struct msg_glob out[MSG_FILTER_MAX])
{
    if (n == 0 || in == NULL) {
        return 0; /* no filter: everything */
    }
    if (n > MSG_FILTER_MAX) {
        n = MSG_FILTER_MAX;
    }
    memcpy(out, in, n * sizeof *in);
    qsort(out, n, sizeof *out, glob_cmp);
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        if (m == 0 || strcmp(out[m - 1].text, out[i].text) != 0) {
            out[m++] = out[i];
        }
    }
    return m;
}

/* What a group is keyed by: its normalized filter, its permission and its interval. */
struct group_key {
    const struct msg_glob *globs, *allow;
    size_t n, n_allow;
    uint32_t every;
    enum msg_space space;
    bool velocity;
};

/* Appends n globs, each followed by a 0 byte, to key at *len. */
static void put_globs(unsigned char *key, size_t *len, const struct msg_glob *g, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        memcpy(key + *len, g[i].text, g[i].len);
        *len += g[i].len;
        key[(*len)++] = 0;
    }
}

static uint64_t group_hash(const struct sub_table *t, const struct group_key *k)
{
    unsigned char key[6 + 1 + 2 * MSG_FILTER_MAX * (MSG_GLOB_MAX + 1)];
    size_t len = 0;
    memcpy(key, &k->every, 4);
    len += 4;
    key[len++] = (unsigned char)k->space;
    key[len++] = k->velocity;
    put_globs(key, &len, k->globs, k->n);
    key[len++] = 0xff; /* never in a glob: the filter ends here */
    put_globs(key, &len, k->allow, k->n_allow);
    return htab_hash(&t->groups, key, len);
}

static bool globs_same(const struct msg_glob *a, const struct msg_glob *b, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        if (strcmp(a[i].text, b[i].text) != 0) {
            return false;
        }
    }
    return true;
}

static bool group_same(const struct sub_group *g, const struct group_key *k)
{
    return g->every == k->every && g->space == k->space && g->velocity == k->velocity &&
           g->n_filters == k->n && g->n_allow == k->n_allow &&
           globs_same(g->filters, k->globs, k->n) && globs_same(g->allow, k->allow, k->n_allow);
}

static bool group_equal(const struct htab_node *n, const void *key)
{
    return group_same(htab_data(n, struct sub_group, node), key);
}

/* Compiles n globs into progs; true if one of them matches every name. The codec refuses a glob
 * that would not compile (MSG_GLOB_ELEMENTS_MAX); one that slipped through matches nothing. */
static bool compile_globs(struct glob_prog *progs, const struct msg_glob *g, size_t n)
{
    bool all = false;
    for (size_t i = 0; i < n; i++) {
        if (glob_compile(&progs[i], g[i].text) != 0) {
            progs[i].never = true;
        }
        all |= progs[i].all;
    }
    return all;
}

/* Compiles g's globs and sizes its bits for the objects of s; they are classified later
 * (sub_classify). A group whose filter and permission both match every name is match_all: no
 * bits at all. */
static bool group_compile(struct sub_group *g, const struct store *s)
{
    size_t n = g->n_filters + g->n_allow;
    g->match_all = n == 0;
    if (g->match_all) {
        return true;
    }
    g->progs = malloc(n * sizeof *g->progs);
    if (g->progs == NULL) {
        return false;
    }
    bool want_all = g->n_filters == 0 || compile_globs(g->progs, g->filters, g->n_filters);
    bool allow_all =
        g->n_allow == 0 || compile_globs(g->progs + g->n_filters, g->allow, g->n_allow);
    if (want_all && allow_all) {
        g->match_all = true;
        free(g->progs);
        g->progs = NULL;
        return true;
    }
    g->classify_end = store_slot_count(s);
    g->n_objects = 0;
    g->bit_words = (g->classify_end + 63) / 64;
    g->bits = g->bit_words ? calloc(g->bit_words, sizeof *g->bits) : NULL;
    if (g->bit_words && g->bits == NULL) {
        free(g->progs);
        g->progs = NULL;
        return false;
    }
    return true;
}

/* The group for k (normalized globs), created if needed; NULL if memory runs out. */
static struct sub_group *group_get(struct sub_table *t, const struct store *s,
                                   const struct group_key *k)
{
    uint64_t h = group_hash(t, k);
    struct htab_node *n = htab_find(&t->groups, h, group_equal, k);
    if (n != NULL) {
        return htab_data(n, struct sub_group, node);
    }
    struct sub_group *g = t->free_groups;
    if (g != NULL) {
        t->free_groups = (struct sub_group *)(void *)g->node.next;
    } else if ((g = malloc(sizeof *g)) == NULL) {
        return NULL;
    }
    memset(g, 0, sizeof *g);
    g->every = k->every;
    g->space = k->space;
    g->velocity = k->velocity;
    g->n_filters = k->n;
    memcpy(g->filters, k->globs, k->n * sizeof *k->globs);
    g->n_allow = k->n_allow;
    memcpy(g->allow, k->allow, k->n_allow * sizeof *k->allow);
    if (!group_compile(g, s)) {
        g->node.next = (struct htab_node *)(void *)t->free_groups;
        t->free_groups = g;
        return NULL;
    }
    t->filtered += !g->match_all;
    queue_init(&g->members);
    g->node.hash = h; /* last_frame_tick 0: its first frame is full for everyone */
    htab_insert(&t->groups, &g->node);
    queue_insert_head(&t->group_list, &g->link);
    return g;
}

static void group_free(struct sub_table *t, struct sub_group *g)
{
    htab_remove(&t->groups, &g->node);
    queue_remove(&g->link);
    t->filtered -= !g->match_all;
    free(g->progs);
    free(g->bits);
    g->progs = NULL;
    g->bits = NULL;
    g->node.next = (struct htab_node *)(void *)t->free_groups;
    t->free_groups = g;
}

static void group_join(struct sub_group *g, struct subscriber *s)
{
    s->group = g;
    queue_insert_head(&g->members, &s->group_link);
    g->n_members++;
    s->need_full = true; /* the first frame after subscribing is full */
    g->n_new++;
}

static void group_leave(struct sub_table *t, struct subscriber *s)
{
    struct sub_group *g = s->group;
    queue_remove(&s->group_link);
    s->group = NULL;
    if (s->need_full) {
        s->need_full = false;
        g->n_new--;
    }
    if (--g->n_members == 0) {
        group_free(t, g);
    }
}

/* True if name matches one of the n programs, or n is 0 (nothing to restrict). */
static bool any_prog(const struct glob_prog *p, size_t n, const char *name, size_t len)
{
    for (size_t i = 0; i < n; i++) {
        if (glob_run(&p[i], name, len)) {
            return true;
        }
    }
    return n == 0;
}

bool sub_group_matches(const struct sub_group *g, const char *name, size_t len)
{
    return g->match_all || (any_prog(g->progs, g->n_filters, name, len) &&
                            any_prog(g->progs + g->n_filters, g->n_allow, name, len));
}

bool sub_group_has(const struct sub_group *g, const struct store_object *o)
{
    if (g->match_all) {
        return true;
    }
    uint32_t w = o->slot / 64;
    return w < g->bit_words && (g->bits[w] >> (o->slot % 64)) & 1;
}

bool sub_group_ready(const struct sub_group *g)
{
    return g->match_all || g->classify_next >= g->classify_end;
}

/* ---- Membership ---------------------------------------------------------------------- */

/* Sets or clears slot's bit in g, growing the bits to cover it; false if they cannot grow. */
static bool set_member(struct sub_group *g, uint32_t slot, bool in)
{
    uint32_t w = slot / 64;
    if (w >= g->bit_words) {
        if (!in) {
            return true; /* beyond the bits: already out */
        }
        uint32_t n = g->bit_words ? g->bit_words : 1;
        while (n <= w) {
            n *= 2;
        }
        uint64_t *m = realloc(g->bits, n * sizeof *m);
        if (m == NULL) {
            return false;
        }
        memset(m + g->bit_words, 0, (n - g->bit_words) * sizeof *m);
        g->bits = m;
        g->bit_words = n;
    }
    uint64_t bit = UINT64_C(1) << (slot % 64);
    bool was = (g->bits[w] & bit) != 0;
    g->n_objects += (uint32_t)(in && !was) - (uint32_t)(!in && was);
    g->bits[w] = in ? g->bits[w] | bit : g->bits[w] & ~bit;
    return true;
}

/* The glob steps classifying a name of len bytes into g costs at most. */
static uint64_t group_cost(const struct sub_group *g, size_t len)
{
    return (uint64_t)(g->n_filters + g->n_allow) * (len ? len : 1);
}

/* Classifies o into g: *in tells whether it matches. False if g's bits cannot grow (o then
 * stays unclassified in g: out of memory, it is not framed for g). */
static bool classify(struct sub_group *g, const struct store_object *o, bool *in)
{
    *in = sub_group_matches(g, o->name, o->name_len);
    return set_member(g, o->slot, *in);
}

/* Classifies o into every filtered group; returns the steps spent, and *any whether o is in at
 * least one of them. */
static uint64_t classify_everywhere(struct sub_table *t, const struct store_object *o, bool *any)
{
    uint64_t spent = 0;
    *any = false;
    for (struct sub_group *g = sub_group_first(t); g != NULL; g = sub_group_next(t, g)) {
        if (!g->match_all) {
            bool in = false;
            *any |= classify(g, o, &in) && in;
            spent += group_cost(g, o->name_len);
        }
    }
    return spent;
}

void sub_object_added(struct sub_table *t, const struct store_object *o)
{
    if (t->filtered == 0) {
        return; /* nothing to classify into; a group created later walks the store */
    }
    if (t->npending == t->pending_cap) {
        uint32_t n = t->pending_cap ? t->pending_cap * 2 : 256;
        uint32_t *p = realloc(t->pending, n * sizeof *p);
        if (p == NULL) {
            bool any;
            classify_everywhere(t, o, &any); /* cannot queue it: do the work now */
            return;
        }
        t->pending = p;
        t->pending_cap = n;
    }
    t->pending[t->npending++] = o->slot;
}

void sub_object_removed(struct sub_table *t, const struct store_object *o)
{
    for (struct sub_group *g = sub_group_first(t); g != NULL; g = sub_group_next(t, g)) {
        if (!g->match_all) {
            (void)set_member(g, o->slot, false); /* clearing never allocates */
        }
    }
}

uint64_t sub_classify(struct sub_table *t, struct store *s, uint64_t tick, uint64_t steps)
{
    uint64_t spent = 0;
    /* Queued objects first, newest first (a slot queued twice is classified twice: harmless).
     * One whose first frame went out before it was classified (a flood used up the budgets) is
     * marked changed, so the groups it joined get it in this tick's delta. */
    while (t->npending > 0 && spent < steps) {
        struct store_object *o = store_at_slot(s, t->pending[--t->npending]);
        if (o != NULL) {
            bool any;
            spent += classify_everywhere(t, o, &any);
            if (any && o->shown_tick < tick) {
                store_mark_changed(s, o, tick);
            }
        }
    }
    for (struct sub_group *g = sub_group_first(t); g != NULL && spent < steps;
         g = sub_group_next(t, g)) {
        while (!sub_group_ready(g) && spent < steps) {
            const struct store_object *o = store_at_slot(s, g->classify_next);
            bool in;
            if (o != NULL) {
                if (!classify(g, o, &in)) {
                    return spent; /* out of memory: try again next tick */
                }
                spent += group_cost(g, o->name_len);
            }
            g->classify_next++;
        }
    }
    return spent;
}

/* ---- Subscribers --------------------------------------------------------------------- */

/* A new subscriber at a, indexed but in no group yet; NULL if memory runs out. */
static struct subscriber *sub_new(struct sub_table *t, const struct netaddr *a)
{
    struct subscriber *s = t->free_subs;
    if (s != NULL) {
        t->free_subs = (struct subscriber *)(void *)s->node.next;
    } else if ((s = malloc(sizeof *s)) == NULL) {
        return NULL;
    }
    memset(s, 0, sizeof *s);
    s->addr = *a;
    queue_init(&s->group_link);
    queue_init(&s->expiry);
    s->node.hash = addr_hash(t, a);
    htab_insert(&t->subs, &s->node);
    return s;
}

int sub_subscribe(struct sub_table *t, const struct store *store, const struct netaddr *a,
                  const struct msg_glob *globs, size_t n, const struct msg_glob *allow,
                  size_t n_allow, uint32_t every, enum msg_space space, bool velocity, double now,
                  double timeout_s, struct subscriber **out, bool *created)
{
    struct msg_glob norm[MSG_FILTER_MAX], norm_allow[MSG_FILTER_MAX];
    struct group_key k = {norm,
                          norm_allow,
                          normalize(globs, n, norm),
                          normalize(allow, n_allow, norm_allow),
                          every == 0 ? 1 : every,
                          space,
                          velocity};
    struct subscriber *s = sub_find(t, a);
    if (s == NULL && htab_count(&t->subs) >= t->max_subscribers) {
        return UV_ENOSPC;
    }
    *created = false;
    if (s == NULL || !group_same(s->group, &k)) {
        struct sub_group *g = group_get(t, store, &k);
        if (g == NULL) {
            return UV_ENOMEM;
        }
        if (s == NULL) {
            if ((s = sub_new(t, a)) == NULL) {
                if (g->n_members == 0) {
                    group_free(t, g);
                }
                return UV_ENOMEM;
            }
            *created = true;
        } else {
            group_leave(t, s);
        }
        group_join(g, s);
    }
    queue_remove(&s->expiry);
    s->expires = now + timeout_s;
    queue_insert_tail(isinf(timeout_s) ? &t->held : &t->expiry, &s->expiry);
    *out = s;
    return 0;
}

void sub_unsubscribe(struct sub_table *t, struct subscriber *s)
{
    htab_remove(&t->subs, &s->node);
    queue_remove(&s->expiry);
    group_leave(t, s);
    s->node.next = (struct htab_node *)(void *)t->free_subs;
    t->free_subs = s;
}

uint32_t sub_expire(struct sub_table *t, double now)
{
    uint32_t n = 0;
    while (!queue_empty(&t->expiry)) {
        struct subscriber *s = queue_data(queue_head(&t->expiry), struct subscriber, expiry);
        if (s->expires > now) {
            break;
        }
        sub_unsubscribe(t, s);
        n++;
    }
    return n;
}

/* ---- Walks and counts ---------------------------------------------------------------- */

struct sub_group *sub_group_first(const struct sub_table *t)
{
    const struct queue *q = queue_head(&t->group_list);
    return q == &t->group_list ? NULL : queue_data(q, struct sub_group, link);
}

struct sub_group *sub_group_next(const struct sub_table *t, const struct sub_group *g)
{
    const struct queue *q = queue_next(&g->link);
    return q == &t->group_list ? NULL : queue_data(q, struct sub_group, link);
}

struct subscriber *sub_member_first(const struct sub_group *g)
{
    const struct queue *q = queue_head(&g->members);
    return q == &g->members ? NULL : queue_data(q, struct subscriber, group_link);
}

struct subscriber *sub_member_next(const struct sub_group *g, const struct subscriber *m)
{
    const struct queue *q = queue_next(&m->group_link);
    return q == &g->members ? NULL : queue_data(q, struct subscriber, group_link);
}

uint32_t sub_count(const struct sub_table *t)
{
    return htab_count(&t->subs);
}

uint32_t sub_group_count(const struct sub_table *t)
{
    return htab_count(&t->groups);
}

uint32_t sub_pending_count(const struct sub_table *t)
{
    return t->npending;
}

uint32_t sub_every(double tick_hz, double hz)
{
    if (!(hz > 0) || hz >= tick_hz) {
        return 1;
    }
    /* The small slack keeps ceil(60 / 30) at 2 when 60 / 30 rounds to 2.0000000000000004. */
    double k = ceil(tick_hz / hz - 1e-9);
    if (k > 4294967295.0) {
        return UINT32_MAX;
    }
    return k < 1 ? 1 : (uint32_t)k;
}
