/* daemon/sub.c: subscriber and group indexes, expiry order, glob matching (see sub.h). */
#include "sub.h"

#include <math.h>
#include <sodium.h>
#include <stdlib.h>
#include <string.h>

#define SUB_BUCKETS_MIN 16

/* ---- Address keys ------------------------------------------------------------------- */

/* Canonical bytes of an address: family, port, address (and IPv6 scope), no padding, so equal
 * addresses give equal keys whatever the sockaddr's unused bytes hold. */
static size_t addr_key(const struct sub_addr *a, unsigned char key[28])
{
    size_t n = 0;
    uint16_t fam = (uint16_t)a->u.sa.sa_family;
    memcpy(key + n, &fam, 2);
    n += 2;
    if (a->u.sa.sa_family == AF_INET) {
        memcpy(key + n, &a->u.in4.sin_port, 2);
        memcpy(key + n + 2, &a->u.in4.sin_addr, 4);
        n += 6;
    } else {
        memcpy(key + n, &a->u.in6.sin6_port, 2);
        memcpy(key + n + 2, &a->u.in6.sin6_addr, 16);
        memcpy(key + n + 18, &a->u.in6.sin6_scope_id, 4);
        n += 22;
    }
    return n;
}

static bool addr_equal(const struct sub_addr *a, const struct sub_addr *b)
{
    unsigned char ka[28], kb[28];
    size_t na = addr_key(a, ka), nb = addr_key(b, kb);
    return na == nb && memcmp(ka, kb, na) == 0;
}

static uint64_t hash_bytes(const struct sub_table *t, const void *p, size_t n)
{
    unsigned char out[crypto_shorthash_BYTES];
    crypto_shorthash(out, p, n, t->key);
    uint64_t h;
    memcpy(&h, out, sizeof h);
    return h;
}

static uint64_t addr_hash(const struct sub_table *t, const struct sub_addr *a)
{
    unsigned char key[28];
    return hash_bytes(t, key, addr_key(a, key));
}

bool sub_addr_set(struct sub_addr *a, const struct sockaddr *sa, socklen_t len)
{
    memset(a, 0, sizeof *a);
    if (sa->sa_family == AF_INET && len >= (socklen_t)sizeof(struct sockaddr_in)) {
        memcpy(&a->u.in4, sa, sizeof a->u.in4);
        a->len = sizeof a->u.in4;
        return true;
    }
    if (sa->sa_family == AF_INET6 && len >= (socklen_t)sizeof(struct sockaddr_in6)) {
        memcpy(&a->u.in6, sa, sizeof a->u.in6);
        a->len = sizeof a->u.in6;
        return true;
    }
    return false;
}

/* ---- Lifecycle ------------------------------------------------------------------------ */

enum msg_err sub_table_init(struct sub_table *t, uint32_t max_subscribers)
{
    memset(t, 0, sizeof *t);
    if (max_subscribers == 0 || sodium_init() < 0) {
        return MSG_ERR_INTERNAL;
    }
    t->max_subscribers = max_subscribers;
    t->buckets = calloc(SUB_BUCKETS_MIN, sizeof *t->buckets);
    t->gbuckets = calloc(SUB_BUCKETS_MIN, sizeof *t->gbuckets);
    if (t->buckets == NULL || t->gbuckets == NULL) {
        free(t->buckets);
        free(t->gbuckets);
        memset(t, 0, sizeof *t);
        return MSG_ERR_INTERNAL;
    }
    t->nbuckets = t->ngbuckets = SUB_BUCKETS_MIN;
    randombytes_buf(t->key, sizeof t->key);
    return MSG_OK;
}

void sub_table_close(struct sub_table *t)
{
    if (t == NULL || t->buckets == NULL) {
        return;
    }
    while (t->oldest != NULL) {
        sub_unsubscribe(t, t->oldest);
    }
    for (struct subscriber *s = t->free_subs, *n; s != NULL; s = n) {
        n = s->hash_next;
        free(s);
    }
    for (struct sub_group *g = t->free_groups, *n; g != NULL; g = n) {
        n = g->hash_next;
        free(g);
    }
    free(t->buckets);
    free(t->gbuckets);
    memset(t, 0, sizeof *t);
}

/* ---- Indexes ------------------------------------------------------------------------- */

struct subscriber *sub_find(const struct sub_table *t, const struct sub_addr *a)
{
    uint64_t h = addr_hash(t, a);
    for (struct subscriber *s = t->buckets[h & (t->nbuckets - 1)]; s != NULL; s = s->hash_next) {
        if (s->hash == h && addr_equal(&s->addr, a)) {
            return s;
        }
    }
    return NULL;
}

/* Doubles the subscriber index when it is full (load 1): amortized O(1) per subscribe. */
static bool grow_subs(struct sub_table *t)
{
    if (t->count < t->nbuckets) {
        return true;
    }
    uint32_t nb = t->nbuckets * 2;
    struct subscriber **b = calloc(nb, sizeof *b);
    if (b == NULL) {
        return false;
    }
    for (uint32_t i = 0; i < t->nbuckets; i++) {
        for (struct subscriber *s = t->buckets[i], *n; s != NULL; s = n) {
            n = s->hash_next;
            s->hash_next = b[s->hash & (nb - 1)];
            b[s->hash & (nb - 1)] = s;
        }
    }
    free(t->buckets);
    t->buckets = b;
    t->nbuckets = nb;
    return true;
}

static bool grow_groups(struct sub_table *t)
{
    if (t->gcount < t->ngbuckets) {
        return true;
    }
    uint32_t nb = t->ngbuckets * 2;
    struct sub_group **b = calloc(nb, sizeof *b);
    if (b == NULL) {
        return false;
    }
    for (uint32_t i = 0; i < t->ngbuckets; i++) {
        for (struct sub_group *g = t->gbuckets[i], *n; g != NULL; g = n) {
            n = g->hash_next;
            g->hash_next = b[g->hash & (nb - 1)];
            b[g->hash & (nb - 1)] = g;
        }
    }
    free(t->gbuckets);
    t->gbuckets = b;
    t->ngbuckets = nb;
    return true;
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

static uint64_t group_hash(const struct sub_table *t, const struct msg_glob *g, size_t n,
                           uint32_t every)
{
    unsigned char key[4 + MSG_FILTER_MAX * (MSG_GLOB_MAX + 1)];
    size_t len = 0;
    memcpy(key, &every, 4);
    len += 4;
    for (size_t i = 0; i < n; i++) {
        memcpy(key + len, g[i].text, g[i].len);
        len += g[i].len;
        key[len++] = 0;
    }
    return hash_bytes(t, key, len);
}

static bool group_same(const struct sub_group *g, const struct msg_glob *globs, size_t n,
                       uint32_t every)
{
    if (g->every != every || g->n_filters != n) {
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        if (strcmp(g->filters[i].text, globs[i].text) != 0) {
            return false;
        }
    }
    return true;
}

/* The group for (globs, every), created if needed; NULL if memory runs out. globs normalized. */
static struct sub_group *group_get(struct sub_table *t, const struct msg_glob *globs, size_t n,
                                   uint32_t every)
{
    uint64_t h = group_hash(t, globs, n, every);
    for (struct sub_group *g = t->gbuckets[h & (t->ngbuckets - 1)]; g != NULL; g = g->hash_next) {
        if (g->hash == h && group_same(g, globs, n, every)) {
            return g;
        }
    }
    if (!grow_groups(t)) {
        return NULL;
    }
    struct sub_group *g = t->free_groups;
    if (g != NULL) {
        t->free_groups = g->hash_next;
    } else if ((g = malloc(sizeof *g)) == NULL) {
        return NULL;
    }
    memset(g, 0, sizeof *g);
    g->every = every;
    g->n_filters = n;
    memcpy(g->filters, globs, n * sizeof *globs);
    g->match_all = n == 0;
    for (size_t i = 0; i < n; i++) {
        if (strcmp(globs[i].text, "*") == 0) {
            g->match_all = true;
        }
    }
    g->hash = h; /* last_frame_tick 0: its first frame is full for everyone */
    g->hash_next = t->gbuckets[h & (t->ngbuckets - 1)];
    t->gbuckets[h & (t->ngbuckets - 1)] = g;
    g->next = t->groups;
    if (t->groups != NULL) {
        t->groups->prev = g;
    }
    t->groups = g;
    t->gcount++;
    return g;
}

static void group_free(struct sub_table *t, struct sub_group *g)
{
    struct sub_group **pp = &t->gbuckets[g->hash & (t->ngbuckets - 1)];
    while (*pp != g) {
        pp = &(*pp)->hash_next;
    }
    *pp = g->hash_next;
    if (g->prev != NULL) {
        g->prev->next = g->next;
    } else {
        t->groups = g->next;
    }
    if (g->next != NULL) {
        g->next->prev = g->prev;
    }
    t->gcount--;
    g->hash_next = t->free_groups;
    t->free_groups = g;
}

static void group_join(struct sub_group *g, struct subscriber *s)
{
    s->group = g;
    s->group_prev = NULL;
    s->group_next = g->members;
    if (g->members != NULL) {
        g->members->group_prev = s;
    }
    g->members = s;
    g->n_members++;
    s->need_full = true; /* the first frame after subscribing is full */
    g->n_new++;
}

static void group_leave(struct sub_table *t, struct subscriber *s)
{
    struct sub_group *g = s->group;
    if (s->group_prev != NULL) {
        s->group_prev->group_next = s->group_next;
    } else {
        g->members = s->group_next;
    }
    if (s->group_next != NULL) {
        s->group_next->group_prev = s->group_prev;
    }
    s->group = NULL;
    if (s->need_full) {
        s->need_full = false;
        g->n_new--;
    }
    if (--g->n_members == 0) {
        group_free(t, g);
    }
}

bool sub_group_matches(const struct sub_group *g, const char *name, size_t len)
{
    if (g->match_all) {
        return true;
    }
    for (size_t i = 0; i < g->n_filters; i++) {
        if (glob_match(g->filters[i].text, name, len)) {
            return true;
        }
    }
    return false;
}

/* ---- Subscribers --------------------------------------------------------------------- */

static void expiry_unlink(struct sub_table *t, struct subscriber *s)
{
    if (s->older != NULL) {
        s->older->newer = s->newer;
    } else {
        t->oldest = s->newer;
    }
    if (s->newer != NULL) {
        s->newer->older = s->older;
    } else {
        t->newest = s->older;
    }
    s->older = s->newer = NULL;
}

static void expiry_append(struct sub_table *t, struct subscriber *s)
{
    s->older = t->newest;
    s->newer = NULL;
    if (t->newest != NULL) {
        t->newest->newer = s;
    } else {
        t->oldest = s;
    }
    t->newest = s;
}

enum msg_err sub_subscribe(struct sub_table *t, const struct sub_addr *a,
                           const struct msg_glob *globs, size_t n, uint32_t every, double now,
                           double timeout_s, struct subscriber **out, bool *created)
{
    struct msg_glob norm[MSG_FILTER_MAX];
    n = normalize(globs, n, norm);
    if (every == 0) {
        every = 1;
    }
    struct subscriber *s = sub_find(t, a);
    if (s == NULL && t->count >= t->max_subscribers) {
        return MSG_ERR_TOO_MANY_SUBSCRIBERS;
    }
    if (s != NULL && group_same(s->group, norm, n, every)) {
        *created = false;
    } else {
        struct sub_group *g = group_get(t, norm, n, every);
        if (g == NULL) {
            return MSG_ERR_INTERNAL;
        }
        if (s == NULL) {
            if (!grow_subs(t)) {
                if (g->n_members == 0) {
                    group_free(t, g);
                }
                return MSG_ERR_INTERNAL;
            }
            s = t->free_subs;
            if (s != NULL) {
                t->free_subs = s->hash_next;
            } else if ((s = malloc(sizeof *s)) == NULL) {
                if (g->n_members == 0) {
                    group_free(t, g);
                }
                return MSG_ERR_INTERNAL;
            }
            memset(s, 0, sizeof *s);
            s->addr = *a;
            s->hash = addr_hash(t, a);
            s->hash_next = t->buckets[s->hash & (t->nbuckets - 1)];
            t->buckets[s->hash & (t->nbuckets - 1)] = s;
            t->count++;
            *created = true;
        } else {
            group_leave(t, s);
            *created = false;
        }
        group_join(g, s);
    }
    if (!*created) {
        expiry_unlink(t, s);
    }
    s->expires = now + timeout_s;
    expiry_append(t, s);
    *out = s;
    return MSG_OK;
}

void sub_unsubscribe(struct sub_table *t, struct subscriber *s)
{
    struct subscriber **pp = &t->buckets[s->hash & (t->nbuckets - 1)];
    while (*pp != s) {
        pp = &(*pp)->hash_next;
    }
    *pp = s->hash_next;
    expiry_unlink(t, s);
    group_leave(t, s);
    t->count--;
    s->hash_next = t->free_subs;
    t->free_subs = s;
}

uint32_t sub_expire(struct sub_table *t, double now)
{
    uint32_t n = 0;
    while (t->oldest != NULL && t->oldest->expires <= now) {
        sub_unsubscribe(t, t->oldest);
        n++;
    }
    return n;
}

uint32_t sub_count(const struct sub_table *t)
{
    return t->count;
}

uint32_t sub_group_count(const struct sub_table *t)
{
    return t->gcount;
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
