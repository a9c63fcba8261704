/* daemon/tap.c: the tap table and the fan-out of entries (tap.h). */
#include "tap.h"

#include <stdlib.h>
#include <string.h>
#include <uv.h>

void tap_table_init(struct tap_table *t, double rate)
{
    memset(t, 0, sizeof *t);
    t->rate = rate;
}

static void tap_free(struct tap *tp)
{
    free(tp->progs);
    tp->progs = NULL;
}

void tap_table_close(struct tap_table *t)
{
    for (uint32_t i = 0; i < t->n; i++)
        tap_free(&t->taps[i]);
    t->n = 0;
}

void tap_set_sink(struct tap_table *t, const struct tap_sink *sink)
{
    t->sink = *sink;
}

/* A tap's burst: a second's worth of entries, and at least one (a rate below 1 a second would
 * otherwise never gather a whole token). */
static double burst(double rate)
{
    return rate > 1 ? rate : 1;
}

void tap_set_rate(struct tap_table *t, double rate)
{
    t->rate = rate;
    for (uint32_t i = 0; i < t->n; i++) {
        if (t->taps[i].tokens > burst(rate))
            t->taps[i].tokens = burst(rate);
    }
}

static struct tap *find(struct tap_table *t, const struct netaddr *a)
{
    for (uint32_t i = 0; i < t->n; i++) {
        if (netaddr_equal(&t->taps[i].addr, a))
            return &t->taps[i];
    }
    return NULL;
}

/* Compiles the filter and the permission into fresh storage; false if memory runs out. */
static bool compile(struct tap *tp, const struct msg_glob *globs, size_t n,
                    const struct msg_glob *allow, size_t n_allow)
{
    const char *texts[2 * MSG_FILTER_MAX];
    for (size_t i = 0; i < n; i++)
        texts[i] = globs[i].text;
    for (size_t i = 0; i < n_allow; i++)
        texts[n + i] = allow[i].text;
    tp->progs = n + n_allow > 0 ? malloc((n + n_allow) * sizeof *tp->progs) : NULL;
    if (n + n_allow > 0 && tp->progs == NULL)
        return false;
    /* the codec refuses a glob that would not compile; one that slipped through matches nothing
       rather than everything */
    struct glob_prog *allow_progs = tp->progs != NULL ? tp->progs + n : NULL; /* NULL + 0 is UB */
    if (glob_set_compile(&tp->filter, tp->progs, texts, n) != 0 ||
        glob_set_compile(&tp->allow, allow_progs, texts + n, n_allow) != 0) {
        tp->filter = (struct glob_set){.n = 0, .all = false, .prog = NULL}; /* matches nothing */
    }
    return true;
}

int tap_subscribe(struct tap_table *t, const struct netaddr *a, const struct msg_glob *globs,
                  size_t n, const struct msg_glob *allow, size_t n_allow, double now,
                  double timeout_s, bool *created)
{
    struct tap *tp = find(t, a);
    *created = tp == NULL;
    if (tp == NULL && t->n == TAP_MAX)
        return UV_ENOSPC;
    struct tap fresh = {.addr = *a, .tokens = burst(t->rate), .last = now};
    if (tp != NULL) { /* a renewal keeps its budget and what it has lost so far */
        fresh.tokens = tp->tokens;
        fresh.last = tp->last;
        fresh.dropped = tp->dropped;
    }
    if (!compile(&fresh, globs, n, allow, n_allow))
        return UV_ENOMEM;
    fresh.expires = now + timeout_s;
    if (tp == NULL)
        tp = &t->taps[t->n++];
    else
        tap_free(tp);
    *tp = fresh;
    return 0;
}

/* Removes taps[i], moving the last one into its place. */
static void remove_at(struct tap_table *t, uint32_t i)
{
    tap_free(&t->taps[i]);
    t->taps[i] = t->taps[--t->n];
}

bool tap_unsubscribe(struct tap_table *t, const struct netaddr *a)
{
    struct tap *tp = find(t, a);
    if (tp == NULL)
        return false;
    remove_at(t, (uint32_t)(tp - t->taps));
    return true;
}

uint32_t tap_expire(struct tap_table *t, double now)
{
    uint32_t gone = 0;
    for (uint32_t i = 0; i < t->n;) {
        if (t->taps[i].expires <= now) {
            remove_at(t, i);
            gone++;
        } else {
            i++;
        }
    }
    return gone;
}

/* Takes one entry from tp's budget at now; false when it is empty. */
static bool take(struct tap *tp, double rate, double now)
{
    if (rate <= 0)
        return true;
    if (now > tp->last) {
        tp->tokens += (now - tp->last) * rate;
        if (tp->tokens > burst(rate))
            tp->tokens = burst(rate);
        tp->last = now;
    }
    if (tp->tokens < 1)
        return false;
    tp->tokens -= 1;
    return true;
}

void tap_publish(struct tap_table *t, struct msg_tap_info *e, double now)
{
    size_t len = 0;
    uint64_t encoded_dropped = UINT64_MAX; /* what buf holds: none yet */
    for (uint32_t i = 0; i < t->n; i++) {
        struct tap *tp = &t->taps[i];
        if (!glob_set_run(&tp->filter, e->name, e->name_len) ||
            !glob_set_run(&tp->allow, e->name, e->name_len))
            continue;
        if (!take(tp, t->rate, now)) {
            tp->dropped++;
            t->dropped++;
            continue;
        }
        if (encoded_dropped != tp->dropped) { /* most taps lose nothing: one encoding serves */
            e->dropped = tp->dropped;
            len = msg_encode_tap(t->buf, sizeof t->buf, e);
            encoded_dropped = tp->dropped;
        }
        if (len == 0 || t->sink.send == NULL)
            continue; /* cannot happen: an entry of valid names fits TAP_ENTRY_MAX */
        t->sink.send(t->sink.ctx, &tp->addr, t->buf, len);
        tp->dropped = 0;
        t->sent++;
    }
}
