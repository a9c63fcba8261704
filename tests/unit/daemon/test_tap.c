/* tests/unit/daemon/test_tap.c: raw taps (tap.h), the table directly and through the request path
 * (daemontest.h, with the tap sink captured here): a subscribe creates a tap and a second one
 * from the same address renews it, a ninth address is refused, unsubscribe and expiry end taps;
 * an entry goes only to the taps whose filter and read permission admit its name; each tap's
 * rate drops what is over it and the next entry says how many; subscribe with "tap":true needs
 * a cookie and, with --keys, admin; every applied set, rotate, delete and batch item gives one
 * entry that reads back with the exact doubles the daemon holds, and a refused update none;
 * stats count taps, entries and drops. Time is passed in. */
#include "daemontest.h"

#include <unistd.h>
#include <uv.h>

/* ---- Capturing entries ----------------------------------------------------------------- */

/* Entries a capture keeps (the tests send far fewer). */
#define SEEN_MAX 512

struct seen_entry {
    struct netaddr to;
    size_t len;
    char data[TAP_ENTRY_MAX + 1]; /* NUL-terminated for strstr */
};

struct seen {
    size_t n;
    struct seen_entry d[SEEN_MAX];
};

/* The tap sink: every entry within TAP_ENTRY_MAX, kept. */
static void on_entry(void *ctx, const struct netaddr *to, const char *buf, size_t len)
{
    struct seen *s = ctx;
    assert_true(len > 0 && len <= TAP_ENTRY_MAX);
    assert_true(s->n < SEEN_MAX);
    struct seen_entry *d = &s->d[s->n++];
    d->to = *to;
    d->len = len;
    memcpy(d->data, buf, len);
    d->data[len] = '\0';
}

static void hook(struct tap_table *t, struct seen *s)
{
    memset(s, 0, sizeof *s);
    tap_set_sink(t, &(struct tap_sink){on_entry, s});
}

/* A tap table at rate (entries a second per tap, 0: no limit) whose entries land in a fresh
 * struct seen; tap_stop closes and frees both. */
static struct seen *tap_start(struct tap_table *t, double rate)
{
    struct seen *s = calloc(1, sizeof *s);
    assert_non_null(s);
    tap_table_init(t, rate);
    hook(t, s);
    return s;
}

static void tap_stop(struct tap_table *t, struct seen *s)
{
    tap_table_close(t);
    free(s);
}

/* Entry i, read back with the reply parser; fails the test unless it is a tap entry. */
static struct msg_reply entry_at(const struct seen *s, size_t i)
{
    assert_true(i < s->n);
    struct msg_reply r;
    const char *detail = NULL;
    enum msg_err e = msg_parse_reply(s->d[i].data, s->d[i].len, &r, NULL, &detail);
    if (e != MSG_OK)
        fail_msg("%s: %s (%s)", s->d[i].data, msg_err_name(e), detail);
    assert_int_equal(r.op, MSG_REPLY_TAP);
    return r;
}

static struct msg_reply last_entry(const struct seen *s)
{
    assert_true(s->n > 0);
    return entry_at(s, s->n - 1);
}

/* Entries sent to `to` from index `from` on. */
static size_t entries_to(const struct seen *s, size_t from, const struct netaddr *to)
{
    size_t n = 0;
    for (size_t i = from; i < s->n; i++)
        n += netaddr_equal(&s->d[i].to, to);
    return n;
}

/* The same bits: -0.0 is not 0.0 here, and every digit counts. */
static bool same_bits(double a, double b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

#define assert_same_double(a, b)                                                                   \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!same_bits(a_, b_))                                                                    \
            fail_msg("%s = %.17g is not %s = %.17g", #a, a_, #b, b_);                              \
    } while (0)

#define assert_same_quat(a, b)                                                                     \
    do {                                                                                           \
        quat qa_ = (a), qb_ = (b);                                                                 \
        assert_same_double(qa_.w, qb_.w);                                                          \
        assert_same_double(qa_.x, qb_.x);                                                          \
        assert_same_double(qa_.y, qb_.y);                                                          \
        assert_same_double(qa_.z, qb_.z);                                                          \
    } while (0)

#define assert_same_vec3(a, b)                                                                     \
    do {                                                                                           \
        vec3 va_ = (a), vb_ = (b);                                                                 \
        assert_same_double(va_.x, vb_.x);                                                          \
        assert_same_double(va_.y, vb_.y);                                                          \
        assert_same_double(va_.z, vb_.z);                                                          \
    } while (0)

/* ---- The table ------------------------------------------------------------------------- */

/* Globs as the codec gives them. */
static size_t globs_of(struct msg_glob *out, const char *const *texts, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        size_t len = strlen(texts[i]);
        assert_true(len <= MSG_GLOB_MAX);
        memcpy(out[i].text, texts[i], len + 1);
        out[i].len = (uint8_t)len;
    }
    return n;
}

/* A set entry of name at now, as the request path would build it. */
static void publish(struct tap_table *t, const char *name, double now)
{
    struct msg_tap_info e = {
        .kind = MSG_OP_SET,
        .name = name,
        .name_len = strlen(name),
        .q = {1, 0, 0, 0},
        .mode = MSG_MODE_SNAP,
        .at = now,
        .arrival = now,
        .source = "127.0.0.1:9",
        .source_len = 11,
    };
    tap_publish(t, &e, now);
}

/* Taps a with filter (nf globs) and allow (na globs) at now for timeout s; returns the result. */
static int subscribe(struct tap_table *t, const struct netaddr *a, const char *const *filter,
                     size_t nf, const char *const *allow, size_t na, double now, double timeout,
                     bool *created)
{
    struct msg_glob g[MSG_FILTER_MAX], p[MSG_FILTER_MAX];
    return tap_subscribe(t, a, g, globs_of(g, filter, nf), p, globs_of(p, allow, na), now, timeout,
                         created);
}

static void a_subscribe_creates_a_tap_and_a_second_from_the_same_address_renews_it(void **state)
{
    (void)state;
    struct tap_table t;
    struct seen *s = tap_start(&t, 0);
    assert_false(tap_active(&t));
    struct netaddr a = dt_addr(4000);
    bool created = false;
    assert_int_equal(subscribe(&t, &a, (const char *[]){"arm/*"}, 1, NULL, 0, 1.0, 10, &created),
                     0);
    assert_true(created);
    assert_true(tap_active(&t));
    assert_int_equal(t.n, 1);
    assert_true(netaddr_equal(&t.taps[0].addr, &a));
    assert_true(t.taps[0].expires == 11.0);
    publish(&t, "arm/x", 1.0);
    publish(&t, "base", 1.0);
    assert_int_equal(s->n, 1);
    assert_string_equal(last_entry(s).name, "arm/x");
    /* the same address again: the same tap, its expiry moved, its filter replaced */
    assert_int_equal(
        subscribe(&t, &a, (const char *[]){"base", "leg-?"}, 2, NULL, 0, 4.0, 10, &created), 0);
    assert_false(created);
    assert_int_equal(t.n, 1);
    assert_true(t.taps[0].expires == 14.0);
    publish(&t, "arm/x", 4.0);
    publish(&t, "base", 4.0);
    publish(&t, "leg-1", 4.0);
    assert_int_equal(s->n, 3);
    assert_string_equal(entry_at(s, 1).name, "base");
    assert_string_equal(entry_at(s, 2).name, "leg-1");
    /* and without a filter it gets every name */
    assert_int_equal(subscribe(&t, &a, NULL, 0, NULL, 0, 5.0, 10, &created), 0);
    assert_false(created);
    publish(&t, "arm/x", 5.0);
    publish(&t, "anything", 5.0);
    assert_int_equal(s->n, 5);
    assert_int_equal(t.sent, 5);
    assert_int_equal(t.dropped, 0);
    tap_stop(&t, s);
}

static void the_ninth_address_is_refused_with_enospc_and_changes_nothing(void **state)
{
    (void)state;
    struct tap_table t;
    tap_table_init(&t, 100);
    bool created;
    for (uint16_t i = 0; i < TAP_MAX; i++) {
        struct netaddr a = dt_addr((uint16_t)(4100 + i));
        assert_int_equal(subscribe(&t, &a, (const char *[]){"x/*"}, 1, (const char *[]){"*"}, 1, 1,
                                   10, &created),
                         0);
        assert_true(created);
    }
    assert_int_equal(t.n, TAP_MAX);
    struct netaddr ninth = dt_addr(4100 + TAP_MAX);
    assert_int_equal(subscribe(&t, &ninth, NULL, 0, NULL, 0, 1, 10, &created), UV_ENOSPC);
    assert_int_equal(t.n, TAP_MAX);
    for (uint32_t i = 0; i < t.n; i++)
        assert_false(netaddr_equal(&t.taps[i].addr, &ninth));
    /* a tap already there may still renew while the table is full */
    struct netaddr third = dt_addr(4102);
    assert_int_equal(subscribe(&t, &third, NULL, 0, NULL, 0, 2, 10, &created), 0);
    assert_false(created);
    assert_int_equal(t.n, TAP_MAX);
    /* and once one ends, the ninth gets its place */
    assert_true(tap_unsubscribe(&t, &third));
    assert_int_equal(subscribe(&t, &ninth, NULL, 0, NULL, 0, 2, 10, &created), 0);
    assert_true(created);
    assert_int_equal(t.n, TAP_MAX);
    tap_table_close(&t);
}

static void unsubscribe_ends_a_tap_and_is_false_for_an_address_without_one(void **state)
{
    (void)state;
    struct tap_table t;
    struct seen *s = tap_start(&t, 0);
    struct netaddr a = dt_addr(4200), b = dt_addr(4201), c = dt_addr(4202), none = dt_addr(4203);
    bool created;
    assert_int_equal(subscribe(&t, &a, (const char *[]){"a/*"}, 1, NULL, 0, 1, 10, &created), 0);
    assert_int_equal(subscribe(&t, &b, (const char *[]){"b/*"}, 1, NULL, 0, 1, 10, &created), 0);
    assert_int_equal(subscribe(&t, &c, (const char *[]){"c/*"}, 1, NULL, 0, 1, 10, &created), 0);
    assert_false(tap_unsubscribe(&t, &none));
    assert_int_equal(t.n, 3);
    assert_true(tap_unsubscribe(&t, &a)); /* the first: the last moves into its place */
    assert_int_equal(t.n, 2);
    assert_false(tap_unsubscribe(&t, &a));
    publish(&t, "a/1", 2);
    publish(&t, "b/1", 2);
    publish(&t, "c/1", 2);
    assert_int_equal(s->n, 2);
    assert_int_equal(entries_to(s, 0, &a), 0);
    assert_int_equal(entries_to(s, 0, &b), 1);
    assert_int_equal(entries_to(s, 0, &c), 1);
    for (size_t i = 0; i < s->n; i++) { /* each kept its own filter through the move */
        struct msg_reply r = entry_at(s, i);
        assert_true(netaddr_equal(&s->d[i].to, r.name[0] == 'b' ? &b : &c));
    }
    assert_true(tap_unsubscribe(&t, &c));
    assert_true(tap_unsubscribe(&t, &b));
    assert_int_equal(t.n, 0);
    assert_false(tap_active(&t));
    publish(&t, "b/1", 3);
    assert_int_equal(s->n, 2);
    tap_stop(&t, s);
}

static void taps_expire_at_their_expiry_and_tap_expire_counts_them(void **state)
{
    (void)state;
    struct tap_table t;
    tap_table_init(&t, 0);
    struct netaddr a = dt_addr(4300), b = dt_addr(4301), c = dt_addr(4302);
    bool created;
    assert_int_equal(subscribe(&t, &a, NULL, 0, NULL, 0, 0.0, 10, &created), 0); /* until 10 */
    assert_int_equal(subscribe(&t, &b, NULL, 0, NULL, 0, 0.0, 10, &created), 0); /* until 10 */
    assert_int_equal(subscribe(&t, &c, NULL, 0, NULL, 0, 5.0, 10, &created), 0); /* until 15 */
    assert_int_equal(tap_expire(&t, 9.999), 0);
    assert_int_equal(t.n, 3);
    assert_int_equal(tap_expire(&t, 10.0), 2); /* at the expiry itself */
    assert_int_equal(t.n, 1);
    assert_true(netaddr_equal(&t.taps[0].addr, &c));
    assert_int_equal(tap_expire(&t, 10.0), 0);
    /* a renewal moves the expiry */
    assert_int_equal(subscribe(&t, &c, NULL, 0, NULL, 0, 12.0, 10, &created), 0); /* until 22 */
    assert_false(created);
    assert_int_equal(tap_expire(&t, 20.0), 0);
    assert_int_equal(tap_expire(&t, 100.0), 1); /* well after */
    assert_int_equal(t.n, 0);
    assert_int_equal(tap_expire(&t, 200.0), 0);
    tap_table_close(&t);
}

/* The ASan build checks that nothing leaks: taps with globs, renewed, then the table closed. */
static void closing_the_table_frees_every_taps_globs(void **state)
{
    (void)state;
    struct tap_table t;
    tap_table_init(&t, 10);
    bool created;
    for (uint16_t i = 0; i < TAP_MAX; i++) {
        struct netaddr a = dt_addr((uint16_t)(4400 + i));
        assert_int_equal(subscribe(&t, &a, (const char *[]){"arm/*", "leg/*"}, 2,
                                   (const char *[]){"arm/*"}, 1, 1, 10, &created),
                         0);
        /* renewed: the old globs are freed, the new ones kept */
        assert_int_equal(subscribe(&t, &a, (const char *[]){"x"}, 1, (const char *[]){"y*", "z*"},
                                   2, 2, 10, &created),
                         0);
        assert_false(created);
    }
    struct netaddr gone = dt_addr(4400);
    assert_true(tap_unsubscribe(&t, &gone));
    assert_int_equal(tap_expire(&t, 0), 0);
    tap_table_close(&t);
    assert_int_equal(t.n, 0);
    assert_false(tap_active(&t));
    tap_table_close(&t); /* a closed table is accepted */
}

static void a_tap_gets_only_the_names_its_filter_admits(void **state)
{
    (void)state;
    struct tap_table t;
    struct seen *s = tap_start(&t, 0);
    struct netaddr a = dt_addr(4500), b = dt_addr(4501);
    bool created;
    assert_int_equal(subscribe(&t, &a, (const char *[]){"arm/*"}, 1, NULL, 0, 1, 10, &created), 0);
    assert_int_equal(
        subscribe(&t, &b, (const char *[]){"base", "leg-?"}, 2, NULL, 0, 1, 10, &created), 0);
    publish(&t, "arm/x", 1);
    publish(&t, "base", 1);
    publish(&t, "leg-2", 1);
    publish(&t, "leg-22", 1);
    publish(&t, "armx", 1);
    assert_int_equal(s->n, 3);
    assert_true(netaddr_equal(&s->d[0].to, &a));
    assert_string_equal(entry_at(s, 0).name, "arm/x");
    assert_true(netaddr_equal(&s->d[1].to, &b));
    assert_string_equal(entry_at(s, 1).name, "base");
    assert_true(netaddr_equal(&s->d[2].to, &b));
    assert_string_equal(entry_at(s, 2).name, "leg-2");
    assert_int_equal(t.sent, 3);
    tap_stop(&t, s);
}

static void the_read_permission_excludes_names_even_when_the_filter_admits_them(void **state)
{
    (void)state;
    struct tap_table t;
    struct seen *s = tap_start(&t, 0);
    struct netaddr a = dt_addr(4600), b = dt_addr(4601), c = dt_addr(4602);
    bool created;
    /* every name asked for, arm/ permitted */
    assert_int_equal(subscribe(&t, &a, NULL, 0, (const char *[]){"arm/*"}, 1, 1, 10, &created), 0);
    /* "*" asked for, arm/ and public/ permitted */
    assert_int_equal(subscribe(&t, &b, (const char *[]){"*"}, 1,
                               (const char *[]){"arm/*", "public/*"}, 2, 1, 10, &created),
                     0);
    /* leg/ asked for, arm/ permitted: nothing */
    assert_int_equal(subscribe(&t, &c, (const char *[]){"leg/*"}, 1, (const char *[]){"arm/*"}, 1,
                               1, 10, &created),
                     0);
    publish(&t, "arm/x", 1);
    publish(&t, "leg/x", 1);
    publish(&t, "public/sun", 1);
    assert_int_equal(entries_to(s, 0, &a), 1);
    assert_int_equal(entries_to(s, 0, &b), 2);
    assert_int_equal(entries_to(s, 0, &c), 0);
    for (size_t i = 0; i < s->n; i++)
        assert_null(strstr(s->d[i].data, "leg/x"));
    tap_stop(&t, s);
}

static void without_a_sink_nothing_is_sent_or_counted_as_sent(void **state)
{
    (void)state;
    struct tap_table t;
    tap_table_init(&t, 0);
    struct netaddr a = dt_addr(4650);
    bool created;
    assert_int_equal(subscribe(&t, &a, NULL, 0, NULL, 0, 1, 10, &created), 0);
    publish(&t, "a", 1); /* nowhere to go: no crash */
    assert_int_equal(t.sent, 0);
    assert_int_equal(t.dropped, 0);
    tap_table_close(&t);
}

static void a_tap_over_its_rate_loses_entries_and_the_next_one_says_how_many(void **state)
{
    (void)state;
    struct tap_table t;
    struct seen *s = tap_start(&t, 5); /* 5 a second, a burst of 5 */
    struct netaddr a = dt_addr(4700);
    bool created;
    assert_int_equal(subscribe(&t, &a, NULL, 0, NULL, 0, 1.0, 10, &created), 0);
    for (int i = 0; i < 8; i++) {
        char name[16];
        snprintf(name, sizeof name, "n%d", i);
        publish(&t, name, 1.0); /* all at the same instant */
    }
    assert_int_equal(s->n, 5);
    for (size_t i = 0; i < 5; i++) {
        struct msg_reply r = entry_at(s, i);
        char name[16];
        snprintf(name, sizeof name, "n%zu", i);
        assert_string_equal(r.name, name); /* the first five, in order */
        assert_int_equal(r.entry.dropped, 0);
        assert_null(strstr(s->d[i].data, "dropped"));
    }
    assert_int_equal(t.sent, 5);
    assert_int_equal(t.dropped, 3);
    assert_int_equal(t.taps[0].dropped, 3);
    /* half a second later there is room again: the first entry tells the loss */
    publish(&t, "later", 1.5);
    assert_int_equal(s->n, 6);
    struct msg_reply r = last_entry(s);
    assert_string_equal(r.name, "later");
    assert_int_equal(r.entry.dropped, 3);
    assert_non_null(strstr(s->d[5].data, "\"dropped\":3"));
    assert_int_equal(t.sent, 6);
    assert_int_equal(t.dropped, 3);
    assert_int_equal(t.taps[0].dropped, 0);
    /* and the one after it has lost nothing */
    publish(&t, "after", 1.75);
    assert_int_equal(s->n, 7);
    assert_int_equal(last_entry(s).entry.dropped, 0);
    assert_null(strstr(s->d[6].data, "dropped"));
    /* a long pause refills the burst, not more: 5 of 7 again */
    for (int i = 0; i < 7; i++)
        publish(&t, "burst", 100.0);
    assert_int_equal(s->n, 12);
    assert_int_equal(t.sent, 12);
    assert_int_equal(t.dropped, 5);
    tap_stop(&t, s);
}

static void each_tap_has_its_own_budget_and_its_own_count_of_losses(void **state)
{
    (void)state;
    struct tap_table t;
    struct seen *s = tap_start(&t, 2);
    /* every order of a losing and a losing-nothing tap: one encoding must not serve both */
    struct netaddr all = dt_addr(4800), arm = dt_addr(4801), all2 = dt_addr(4802),
                   arm2 = dt_addr(4803);
    bool created;
    assert_int_equal(subscribe(&t, &arm, (const char *[]){"arm/*"}, 1, NULL, 0, 1, 10, &created),
                     0);
    assert_int_equal(subscribe(&t, &all, NULL, 0, NULL, 0, 1, 10, &created), 0);
    assert_int_equal(subscribe(&t, &all2, NULL, 0, NULL, 0, 1, 10, &created), 0);
    assert_int_equal(subscribe(&t, &arm2, (const char *[]){"arm/*"}, 1, NULL, 0, 1, 10, &created),
                     0);
    publish(&t, "x", 1.0);
    publish(&t, "y", 1.0);
    publish(&t, "z", 1.0);     /* lost by all and all2 */
    publish(&t, "arm/a", 1.0); /* lost by all and all2, sent to arm and arm2 */
    assert_int_equal(entries_to(s, 0, &arm), 1);
    assert_int_equal(entries_to(s, 0, &arm2), 1);
    assert_int_equal(entries_to(s, 0, &all), 2);
    assert_int_equal(entries_to(s, 0, &all2), 2);
    assert_int_equal(t.dropped, 4);
    size_t from = s->n;
    publish(&t, "arm/b", 2.0); /* one second later: every tap has room */
    assert_int_equal(s->n, from + 4);
    for (size_t i = from; i < s->n; i++) {
        struct msg_reply r = entry_at(s, i);
        assert_string_equal(r.name, "arm/b");
        if (netaddr_equal(&s->d[i].to, &arm) || netaddr_equal(&s->d[i].to, &arm2))
            assert_int_equal(r.entry.dropped, 0);
        else
            assert_int_equal(r.entry.dropped, 2);
    }
    assert_int_equal(t.sent, 6 + 4);
    tap_stop(&t, s);
}

static void rate_zero_means_no_limit(void **state)
{
    (void)state;
    struct tap_table t;
    struct seen *s = tap_start(&t, 0);
    struct netaddr a = dt_addr(4900);
    bool created;
    assert_int_equal(subscribe(&t, &a, NULL, 0, NULL, 0, 1.0, 10, &created), 0);
    for (int i = 0; i < SEEN_MAX; i++)
        publish(&t, "n", 1.0);
    assert_int_equal(s->n, SEEN_MAX);
    assert_int_equal(t.sent, SEEN_MAX);
    assert_int_equal(t.dropped, 0);
    for (size_t i = 0; i < s->n; i++)
        assert_null(strstr(s->d[i].data, "dropped"));
    tap_stop(&t, s);
}

/* A rate below one a second still lets an entry through now and then (its burst is one). */
static void a_rate_below_one_a_second_still_sends(void **state)
{
    (void)state;
    struct tap_table t;
    struct seen *s = tap_start(&t, 0.5);
    struct netaddr a = dt_addr(4901);
    bool created;
    assert_int_equal(subscribe(&t, &a, NULL, 0, NULL, 0, 1.0, 100, &created), 0);
    publish(&t, "n", 1.0); /* the burst of one */
    publish(&t, "n", 1.5); /* a quarter of a token since */
    assert_int_equal(s->n, 1);
    publish(&t, "n", 3.5); /* two seconds later: a whole token again */
    assert_int_equal(s->n, 2);
    assert_non_null(strstr(s->d[1].data, "\"dropped\":1"));
    tap_stop(&t, s);
}

static void lowering_the_rate_caps_each_taps_burst(void **state)
{
    (void)state;
    struct tap_table t;
    struct seen *s = tap_start(&t, 10);
    struct netaddr a = dt_addr(5000);
    bool created;
    assert_int_equal(subscribe(&t, &a, NULL, 0, NULL, 0, 1.0, 10, &created), 0);
    tap_set_rate(&t, 3); /* its full burst of 10 is cut to 3 */
    assert_true(t.rate == 3);
    for (int i = 0; i < 5; i++)
        publish(&t, "n", 1.0);
    assert_int_equal(s->n, 3);
    assert_int_equal(t.dropped, 2);
    /* refilled at the new rate: a third of a second gives one */
    publish(&t, "m", 1.0 + 1.0 / 3 + 1e-9);
    assert_int_equal(s->n, 4);
    assert_int_equal(last_entry(s).entry.dropped, 2);
    /* and to no limit at all */
    tap_set_rate(&t, 0);
    for (int i = 0; i < 20; i++)
        publish(&t, "n", 1.5);
    assert_int_equal(s->n, 24);
    assert_int_equal(t.dropped, 2);
    tap_stop(&t, s);
}

static void a_renewal_keeps_the_budget_and_the_losses_so_far(void **state)
{
    (void)state;
    struct tap_table t;
    struct seen *s = tap_start(&t, 2);
    struct netaddr a = dt_addr(5100);
    bool created;
    assert_int_equal(subscribe(&t, &a, NULL, 0, NULL, 0, 1.0, 10, &created), 0);
    for (int i = 0; i < 3; i++)
        publish(&t, "n", 1.0);
    assert_int_equal(s->n, 2);
    /* renewing at once does not refill it, nor forget the loss */
    assert_int_equal(subscribe(&t, &a, NULL, 0, NULL, 0, 1.0, 10, &created), 0);
    assert_false(created);
    publish(&t, "n", 1.0);
    assert_int_equal(s->n, 2);
    assert_int_equal(t.dropped, 2);
    publish(&t, "n", 1.5);
    assert_int_equal(s->n, 3);
    assert_int_equal(last_entry(s).entry.dropped, 2);
    tap_stop(&t, s);
}

/* ---- The request path ------------------------------------------------------------------ */

static struct seen *seen; /* what the daemon under test sent to its taps */

/* A daemon (cfg NULL: daemontest's defaults) whose tap entries land in `seen`. */
static struct dt *tapped(const struct config *cfg)
{
    struct dt *t = dt_new(cfg);
    if (seen == NULL) {
        seen = calloc(1, sizeof *seen);
        assert_non_null(seen);
    }
    hook(&t->st.taps, seen);
    return t;
}

static int teardown_seen(void **state)
{
    (void)state;
    free(seen);
    seen = NULL;
    return 0;
}

/* Sends a request of body (a JSON object) with a fresh cookie for a added, from a at now. */
static struct msg_reply send_with_cookie(struct dt *t, const struct netaddr *a, const char *body,
                                         double now)
{
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[1024];
    dt_cookie(t, a, now, cookie);
    size_t n = strlen(body);
    assert_true(n > 2 && body[n - 1] == '}' && n + 80 < sizeof req);
    snprintf(req, sizeof req, "%.*s,\"cookie\":\"%s\"}", (int)(n - 1), body, cookie);
    assert_int_equal(dt_send(t, a, req, now), 1);
    return dt_last(t);
}

/* A tap at a (filter: `,"filter":..` or ""), which must be granted. */
static void tap_at(struct dt *t, const struct netaddr *a, const char *filter, double now)
{
    char body[256];
    snprintf(body, sizeof body, "{\"op\":\"subscribe\",\"tap\":true%s}", filter);
    struct msg_reply r = send_with_cookie(t, a, body, now);
    if (r.op != MSG_REPLY_SUBSCRIBED)
        fail_msg("tap refused: %s", dt_last_raw(t)->data);
    assert_true(r.tap);
}

/* Sends text from a at now, expecting no reply (an update without ack). */
static void quietly(struct dt *t, const struct netaddr *a, const char *text, double now)
{
    size_t n = dt_send(t, a, text, now);
    if (n != 0)
        fail_msg("%s: answered %s", text, dt_last_raw(t)->data);
}

static void a_tap_subscribe_needs_a_cookie_and_is_answered_with_the_tap_fields(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL);
    struct netaddr a = dt_addr(6000), s = dt_addr(6001);
    /* without a cookie: a challenge (padded so that it fits), and no tap */
    char req[256] = "{\"op\":\"subscribe\",\"tap\":true,\"id\":9}";
    size_t n = msg_pad(req, strlen(req), sizeof req - 1, MSG_PAD_MIN);
    req[n] = '\0';
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_CHALLENGE);
    assert_int_equal(t->st.taps.n, 0);
    /* unpadded: at most a challenge, and still no tap */
    if (dt_send(t, &a, "{\"op\":\"subscribe\",\"tap\":true}", 1.0) > 0)
        assert_int_equal(dt_last(t).op, MSG_REPLY_CHALLENGE);
    assert_int_equal(t->st.taps.n, 0);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0]}", 1.0);
    assert_int_equal(seen->n, 0);
    /* with one: {"op":"subscribed","expires":10,"tap":true,"rate":10000,"id":9} */
    struct msg_reply r =
        send_with_cookie(t, &a, "{\"op\":\"subscribe\",\"tap\":true,\"id\":9}", 1.0);
    assert_int_equal(r.op, MSG_REPLY_SUBSCRIBED);
    assert_true(r.tap);
    assert_true(r.expires == 10.0);
    assert_true(r.tap_rate == 10000.0);
    assert_string_equal(r.id.text, "9");
    assert_int_equal(r.every, 0); /* no hz or every: a tap has no frames */
    assert_null(strstr(dt_last_raw(t)->data, "\"hz\""));
    assert_null(strstr(dt_last_raw(t)->data, "\"every\""));
    assert_non_null(strstr(dt_last_raw(t)->data, "\"tap\":true"));
    assert_int_equal(t->st.taps.n, 1);
    assert_int_equal(sub_count(&t->st.subs), 0); /* a tap is not a subscription */
    /* the rate said is --tap-rate */
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 0;
    cfg.tap_rate = 0;
    cfg.sub_timeout_s = 2.5;
    struct dt *u = tapped(&cfg);
    r = send_with_cookie(u, &a, "{\"op\":\"subscribe\",\"tap\":true}", 1.0);
    assert_true(r.tap);
    assert_true(r.tap_rate == 0);
    assert_true(r.expires == 2.5);
    assert_true(u->st.taps.taps[0].expires == 3.5);
    dt_free(u);
    dt_free(t);
}

static void a_tap_takes_no_hz_space_or_velocity(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL);
    struct netaddr a = dt_addr(6100);
    static const char *const bad[] = {
        "{\"op\":\"subscribe\",\"tap\":true,\"hz\":10}",
        "{\"op\":\"subscribe\",\"tap\":true,\"space\":\"local\"}",
        "{\"op\":\"subscribe\",\"tap\":true,\"velocity\":true}",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct msg_reply r = send_with_cookie(t, &a, bad[i], 1.0);
        assert_int_equal(r.op, MSG_REPLY_ERROR);
        assert_int_equal(r.code, MSG_ERR_BAD_VALUE);
    }
    struct msg_reply r = send_with_cookie(t, &a, "{\"op\":\"subscribe\",\"tap\":\"yes\"}", 1.0);
    assert_int_equal(r.code, MSG_ERR_BAD_TYPE);
    assert_int_equal(t->st.taps.n, 0);
    assert_int_equal(sub_count(&t->st.subs), 0);
    /* "tap":false is an ordinary subscription */
    r = send_with_cookie(t, &a, "{\"op\":\"subscribe\",\"tap\":false,\"hz\":10}", 1.0);
    assert_int_equal(r.op, MSG_REPLY_SUBSCRIBED);
    assert_false(r.tap);
    assert_int_equal(t->st.taps.n, 0);
    assert_int_equal(sub_count(&t->st.subs), 1);
    dt_free(t);
}

/* The ninth address is too_many_subscribers, with TAP_MAX in its detail. */
static void a_ninth_tap_is_too_many_subscribers(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL);
    for (uint16_t i = 0; i < TAP_MAX; i++) {
        struct netaddr a = dt_addr((uint16_t)(6200 + i));
        tap_at(t, &a, "", 1.0);
    }
    struct netaddr ninth = dt_addr(6200 + TAP_MAX);
    struct msg_reply r = send_with_cookie(t, &ninth, "{\"op\":\"subscribe\",\"tap\":true}", 1.0);
    assert_int_equal(r.op, MSG_REPLY_ERROR);
    assert_int_equal(r.code, MSG_ERR_TOO_MANY_SUBSCRIBERS);
    assert_non_null(strstr(r.detail, "8"));
    assert_int_equal(t->st.taps.n, TAP_MAX);
    /* a frame subscription is still to be had */
    r = send_with_cookie(t, &ninth, "{\"op\":\"subscribe\"}", 1.0);
    assert_int_equal(r.op, MSG_REPLY_SUBSCRIBED);
    dt_free(t);
}

/* With --keys: the keys of the tests below. */
static struct dt *keyed(void)
{
    struct config cfg;
    dt_keyed_config(&cfg,
                    "arm " DT_SECRET " write:arm/* write:leg/* read:arm/*\n"
                    "ops " DT_SECRET " admin read:*\n"
                    "watch " DT_SECRET " admin read:arm/*\n"
                    "audit " DT_SECRET " admin\n",
                    "read:*");
    struct dt *t = tapped(&cfg);
    unlink(cfg.keys);
    return t;
}

/* Sends body signed as key (with a fresh cookie) from a at now; returns how many replies. */
static size_t send_signed(struct dt *t, const struct netaddr *a, const char *body, const char *key,
                          uint64_t ctr, double now)
{
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[1024];
    dt_cookie(t, a, now, cookie);
    dt_sign(req, sizeof req, body, cookie, key, ctr);
    return dt_send(t, a, req, now);
}

static void with_keys_only_an_admin_key_may_tap(void **state)
{
    (void)state;
    struct dt *t = keyed();
    struct netaddr a = dt_addr(6300), w = dt_addr(6301);
    const char *tap = "{\"op\":\"subscribe\",\"tap\":true}";
    /* a key without admin, and anonymous (which may read everything here): forbidden */
    assert_int_equal(send_signed(t, &a, tap, "arm", 1, 1.0), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_FORBIDDEN);
    assert_int_equal(send_with_cookie(t, &a, tap, 1.0).code, MSG_ERR_FORBIDDEN);
    assert_int_equal(t->st.taps.n, 0);
    /* an admin key: the tap */
    assert_int_equal(send_signed(t, &a, tap, "ops", 1, 1.0), 1);
    struct msg_reply r = dt_last(t);
    assert_int_equal(r.op, MSG_REPLY_SUBSCRIBED);
    assert_true(r.tap);
    assert_int_equal(t->st.taps.n, 1);
    /* a signed set: its entry names the key; an anonymous delete's names none */
    assert_int_equal(
        send_signed(t, &w, "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[1,0,0,0]}", "arm", 2, 1.5),
        0);
    assert_int_equal(seen->n, 1);
    r = last_entry(seen);
    assert_string_equal(r.name, "arm/a");
    assert_true(r.entry.has_key);
    assert_string_equal(r.entry.key, "arm");
    assert_non_null(strstr(seen->d[0].data, "\"key\":\"arm\""));
    assert_int_equal(send_signed(t, &w, "{\"op\":\"delete\",\"name\":\"arm/a\"}", "arm", 3, 1.6),
                     1); /* a delete is always answered */
    assert_int_equal(seen->n, 2);
    assert_int_equal(last_entry(seen).entry.kind, MSG_OP_DELETE);
    assert_string_equal(last_entry(seen).entry.key, "arm");
    dt_free(t);
}

static void an_admin_tap_carries_only_what_its_key_may_read(void **state)
{
    (void)state;
    struct dt *t = keyed();
    struct netaddr watch = dt_addr(6400), ops = dt_addr(6401), w = dt_addr(6402);
    assert_int_equal(send_signed(t, &watch, "{\"op\":\"subscribe\",\"tap\":true,\"filter\":\"*\"}",
                                 "watch", 1, 1.0),
                     1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_SUBSCRIBED);
    assert_int_equal(send_signed(t, &ops, "{\"op\":\"subscribe\",\"tap\":true}", "ops", 1, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_SUBSCRIBED);
    uint64_t ctr = 10;
    assert_int_equal(send_signed(t, &w, "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[1,0,0,0]}",
                                 "arm", ctr++, 1.1),
                     0);
    assert_int_equal(send_signed(t, &w, "{\"op\":\"set\",\"name\":\"leg/b\",\"q\":[1,0,0,0]}",
                                 "arm", ctr++, 1.1),
                     0);
    assert_int_equal(entries_to(seen, 0, &ops), 2);
    assert_int_equal(entries_to(seen, 0, &watch), 1);
    for (size_t i = 0; i < seen->n; i++) {
        if (netaddr_equal(&seen->d[i].to, &watch))
            assert_string_equal(entry_at(seen, i).name, "arm/a");
    }
    dt_free(t);
}

/* PROTOCOL.md: admin is "a tap (of the names its read permissions allow)"; an admin key with no
 * read permission may read nothing (a frame subscription of it is forbidden), so its tap must
 * carry nothing (or be forbidden). */
static void an_admin_key_without_read_permission_sees_no_names(void **state)
{
    (void)state;
    struct dt *t = keyed();
    struct netaddr audit = dt_addr(6500), w = dt_addr(6501);
    /* the same key may not have frames: it reads nothing */
    assert_int_equal(send_signed(t, &audit, "{\"op\":\"subscribe\"}", "audit", 1, 1.0), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_FORBIDDEN);
    assert_int_equal(send_signed(t, &audit, "{\"op\":\"subscribe\",\"tap\":true}", "audit", 2, 1.0),
                     1);
    assert_int_equal(send_signed(t, &w, "{\"op\":\"set\",\"name\":\"arm/secret\",\"q\":[1,0,0,0]}",
                                 "arm", 1, 1.1),
                     0);
    size_t got = entries_to(seen, 0, &audit);
    dt_free(t); /* first: a failure below must not leak the daemon */
    if (got != 0)
        fail_msg("a key that may read nothing got %s", seen->d[0].data);
}

/* A tiny clock_offset replica gives the sample time the daemon computes for a t. */
static double mapped(struct clock_offset *c, double t, double arrival)
{
    (void)clock_observe(c, t, arrival);
    return clock_map(c, t, arrival);
}

static void a_set_gives_one_entry_with_the_exact_pose_and_what_the_sender_sent(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL);
    struct netaddr tp = dt_addr(6600), s = dt_addr(6601);
    tap_at(t, &tp, "", 1.0);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"arm/base\",\"q\":[1,0,0,0]}", 1.5);
    assert_int_equal(seen->n, 1);
    struct clock_offset clock;
    clock_init(&clock);
    struct rng rng = {0x7a9};
    for (int i = 0; i < 50; i++) {
        quat q = rng_quat(&rng);
        vec3 p = {rng_unit(&rng) - 0.5, 1e-7 * rng_unit(&rng), 123.456 * rng_unit(&rng)};
        double now = 2.0 + 0.013 * i, sent_t = 1041.25 + 0.0131 * i;
        char req[512];
        snprintf(req, sizeof req,
                 "{\"op\":\"set\",\"name\":\"arm/wrist\",\"q\":[%.17g,%.17g,%.17g,%.17g],"
                 "\"p\":[%.17g,%.17g,%.17g],\"parent\":\"arm/base\",\"mode\":\"interp\","
                 "\"seq\":%d,\"t\":%.17g}",
                 q.w, q.x, q.y, q.z, p.x, p.y, p.z, 17 + i, sent_t);
        size_t before = seen->n;
        quietly(t, &s, req, now);
        assert_int_equal(seen->n, before + 1); /* one entry for one set */
        assert_true(netaddr_equal(&seen->d[before].to, &tp));
        const struct store_object *o = store_find(&t->st.store, "arm/wrist", 9);
        assert_non_null(o);
        struct msg_reply r = last_entry(seen);
        assert_int_equal(r.entry.kind, MSG_OP_SET);
        assert_string_equal(r.name, "arm/wrist");
        assert_same_quat(r.q, o->target); /* the target it made, to the last bit */
        assert_rot_near(r.q, q, 1e-14);
        assert_true(r.entry.has_p);
        assert_same_vec3(r.p, o->target_p);
        assert_same_vec3(r.p, p);
        assert_true(r.has_parent);
        assert_string_equal(r.parent, "arm/base");
        assert_int_equal(r.mode, MSG_MODE_INTERP);
        assert_false(r.entry.teleport);
        assert_true(r.has_seq);
        assert_int_equal(r.seq, 17 + i);
        assert_true(r.entry.has_t);
        assert_same_double(r.entry.t, sent_t);
        assert_same_double(r.entry.at, mapped(&clock, sent_t, now));
        assert_true(r.entry.at <= now);
        assert_same_double(r.entry.arrival, now);
        assert_string_equal(r.entry.source, "127.0.0.1:6601");
        assert_false(r.entry.has_key);
        assert_int_equal(r.entry.dropped, 0);
    }
    /* the first, without seq, t or p: none in its entry; at is the arrival; a root */
    struct msg_reply r = entry_at(seen, 0);
    assert_string_equal(r.name, "arm/base");
    assert_false(r.has_seq);
    assert_false(r.entry.has_t);
    assert_false(r.entry.has_p);
    assert_false(r.has_parent);
    assert_non_null(strstr(seen->d[0].data, "\"parent\":null"));
    assert_int_equal(r.mode, MSG_MODE_FOLLOW); /* --mode */
    assert_same_double(r.entry.at, 1.5);
    assert_same_double(r.entry.arrival, 1.5);
    assert_same_quat(r.q, ((quat){1, 0, 0, 0}));
    /* a teleport says so */
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"arm/base\",\"q\":[0,0,0,1],\"teleport\":true}", 3.0);
    r = last_entry(seen);
    assert_true(r.entry.teleport);
    assert_same_quat(r.q, ((quat){0, 0, 0, 1}));
    dt_free(t);
}

static void a_rotate_entry_carries_the_composed_target(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL);
    struct netaddr tp = dt_addr(6700), s = dt_addr(6701);
    tap_at(t, &tp, "", 1.0);
    quat z3 = quat_z(0.3);
    char req[512];
    snprintf(req, sizeof req,
             "{\"op\":\"set\",\"name\":\"turret\",\"q\":[%.17g,%.17g,%.17g,%.17g],"
             "\"mode\":\"snap\"}",
             z3.w, z3.x, z3.y, z3.z);
    quietly(t, &s, req, 1.0);
    /* world frame: delta * target */
    quietly(t, &s, "{\"op\":\"rotate\",\"name\":\"turret\",\"axis\":[0,0,1],\"angle\":0.2}", 1.1);
    const struct store_object *o = store_find(&t->st.store, "turret", 6);
    struct msg_reply r = last_entry(seen);
    assert_int_equal(seen->n, 2);
    assert_int_equal(r.entry.kind, MSG_OP_ROTATE);
    assert_string_equal(r.name, "turret");
    assert_same_quat(r.q, o->target);
    assert_rot_near(r.q, quat_z(0.5), 1e-12);
    assert_int_equal(r.mode, MSG_MODE_SNAP);
    assert_false(r.entry.has_p);
    /* local frame with a translation: p += rotate(target, dp), then target * delta */
    quietly(t, &s,
            "{\"op\":\"set\",\"name\":\"cart\",\"rotvec\":[0,0,1.5707963267948966],"
            "\"p\":[1,2,3],\"mode\":\"snap\"}",
            1.2);
    quietly(t, &s,
            "{\"op\":\"rotate\",\"name\":\"cart\",\"rotvec\":[0,0,0.25],\"dp\":[0.5,0,0],"
            "\"frame\":\"local\",\"seq\":3}",
            1.3);
    o = store_find(&t->st.store, "cart", 4);
    r = last_entry(seen);
    assert_int_equal(seen->n, 4);
    assert_int_equal(r.entry.kind, MSG_OP_ROTATE);
    assert_same_quat(r.q, o->target);
    assert_rot_near(r.q, quat_z(1.5707963267948966 + 0.25), 1e-12);
    assert_true(r.entry.has_p);
    assert_same_vec3(r.p, o->target_p);
    assert_true(fabs(r.p.x - 1) < 1e-12 && fabs(r.p.y - 2.5) < 1e-12 && fabs(r.p.z - 3) < 1e-12);
    assert_true(r.has_seq && r.seq == 3);
    /* a rotate of a new object: the delta itself */
    quietly(t, &s, "{\"op\":\"rotate\",\"name\":\"fresh\",\"axis\":[1,0,0],\"angle\":0.7}", 1.4);
    o = store_find(&t->st.store, "fresh", 5);
    r = last_entry(seen);
    assert_same_quat(r.q, o->target);
    assert_rot_near(r.q, quat_from_axis_angle((vec3){1, 0, 0}, 0.7), 1e-12);
    /* a set of what the entry says reproduces the target */
    snprintf(req, sizeof req,
             "{\"op\":\"set\",\"name\":\"copy\",\"q\":[%.17g,%.17g,%.17g,%.17g],\"mode\":\"snap\"}",
             r.q.w, r.q.x, r.q.y, r.q.z);
    quietly(t, &s, req, 1.5);
    assert_same_quat(store_find(&t->st.store, "copy", 4)->target, o->target);
    dt_free(t);
}

static void each_item_of_a_batch_gives_its_own_entry(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL);
    struct netaddr tp = dt_addr(6800), s = dt_addr(6801);
    tap_at(t, &tp, "", 1.0);
    t->sink.proven = true; /* the batch's ack in full */
    assert_int_equal(dt_send(t, &s,
                             "{\"op\":\"batch\",\"ack\":true,\"items\":["
                             "{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0],\"seq\":5},"
                             "{\"op\":\"set\",\"name\":\"bad name\",\"q\":[1,0,0,0]},"
                             "{\"op\":\"set\",\"name\":\"b\",\"p\":[0,1,0],\"parent\":\"a\"},"
                             "{\"op\":\"set\",\"name\":\"a\",\"q\":[0,1,0,0],\"seq\":4},"
                             "{\"op\":\"rotate\",\"name\":\"a\",\"rotvec\":[0,0,1],\"seq\":6},"
                             "{\"op\":\"delete\",\"name\":\"ghost\"},"
                             "{\"op\":\"delete\",\"name\":\"b\"}]}",
                             2.0),
                     1);
    struct msg_reply ack = dt_last(t);
    assert_int_equal(ack.applied, 4);
    assert_int_equal(seen->n, 4); /* the applied items, in order; the refused ones none */
    static const struct {
        const char *name;
        enum msg_op kind;
    } want[] = {{"a", MSG_OP_SET}, {"b", MSG_OP_SET}, {"a", MSG_OP_ROTATE}, {"b", MSG_OP_DELETE}};
    for (size_t i = 0; i < 4; i++) {
        struct msg_reply r = entry_at(seen, i);
        assert_string_equal(r.name, want[i].name);
        assert_int_equal(r.entry.kind, want[i].kind);
        assert_same_double(r.entry.arrival, 2.0);
        assert_string_equal(r.entry.source, "127.0.0.1:6801");
    }
    assert_true(entry_at(seen, 0).seq == 5);
    struct msg_reply b = entry_at(seen, 1);
    assert_true(b.has_parent);
    assert_string_equal(b.parent, "a");
    assert_true(b.entry.has_p);
    assert_same_vec3(b.p, ((vec3){0, 1, 0}));
    struct msg_reply rot = entry_at(seen, 2);
    assert_true(rot.seq == 6);
    assert_same_quat(rot.q, store_find(&t->st.store, "a", 1)->target);
    assert_rot_near(rot.q, quat_z(1), 1e-12);
    dt_free(t);
}

static void a_delete_gives_a_delete_entry(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL);
    struct netaddr tp = dt_addr(6900), s = dt_addr(6901);
    tap_at(t, &tp, "", 1.0);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"arm/old\",\"q\":[0,1,0,0],\"p\":[1,2,3]}", 1.0);
    assert_int_equal(dt_send(t, &s, "{\"op\":\"delete\",\"name\":\"arm/old\"}", 12.5), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_ACK);
    assert_int_equal(seen->n, 2);
    struct msg_reply r = last_entry(seen);
    assert_int_equal(r.entry.kind, MSG_OP_DELETE);
    assert_string_equal(r.name, "arm/old");
    assert_same_double(r.entry.at, 12.5);
    assert_same_double(r.entry.arrival, 12.5);
    assert_string_equal(r.entry.source, "127.0.0.1:6901");
    assert_false(r.entry.has_key);
    /* {"op":"tap","kind":"delete","name":"arm/old","at":12.5,"arrival":12.5,"source":".."} */
    static const char want[] = "{\"op\":\"tap\",\"kind\":\"delete\",\"name\":\"arm/old\","
                               "\"at\":12.5,\"arrival\":12.5,\"source\":\"127.0.0.1:6901\"}";
    assert_string_equal(seen->d[1].data, want);
    /* a delete of a name that is not there is refused: no entry */
    assert_int_equal(dt_send(t, &s, "{\"op\":\"delete\",\"name\":\"arm/old\"}", 13.0), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_UNKNOWN_NAME);
    assert_int_equal(seen->n, 2);
    dt_free(t);
}

static void a_refused_update_gives_no_entry(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL);
    struct netaddr tp = dt_addr(7000), s = dt_addr(7001);
    tap_at(t, &tp, "", 1.0);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0],\"seq\":5}", 1.0);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"b\",\"q\":[1,0,0,0],\"parent\":\"a\"}", 1.0);
    assert_int_equal(seen->n, 2);
    static const struct {
        const char *req;
        enum msg_err code;
    } refused[] = {
        /* stale: an old seq, and the same one */
        {"{\"op\":\"set\",\"name\":\"a\",\"q\":[0,1,0,0],\"seq\":4,\"ack\":true}", MSG_ERR_STALE},
        {"{\"op\":\"rotate\",\"name\":\"a\",\"rotvec\":[0,0,1],\"seq\":5,\"ack\":true}",
         MSG_ERR_STALE},
        /* a parent that is not there, or a cycle */
        {"{\"op\":\"set\",\"name\":\"c\",\"q\":[1,0,0,0],\"parent\":\"nobody\",\"ack\":true}",
         MSG_ERR_UNKNOWN_NAME},
        {"{\"op\":\"set\",\"name\":\"a\",\"parent\":\"b\",\"ack\":true}", MSG_ERR_CYCLE},
        /* not even parsed */
        {"{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0]}", MSG_ERR_BAD_ORIENTATION},
    };
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
        assert_int_equal(dt_send(t, &s, refused[i].req, 2.0), 1);
        struct msg_reply r = dt_last(t);
        if (r.op != MSG_REPLY_ERROR || r.code != refused[i].code)
            fail_msg("case %zu: %s", i, dt_last_raw(t)->data);
        assert_int_equal(seen->n, 2);
    }
    assert_null(store_find(&t->st.store, "c", 1));
    /* an interp sample at a time already held is stale too */
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"i\",\"q\":[1,0,0,0],\"mode\":\"interp\",\"t\":5}",
            3.0);
    assert_int_equal(seen->n, 3);
    assert_int_equal(
        dt_send(t, &s,
                "{\"op\":\"set\",\"name\":\"i\",\"q\":[0,1,0,0],\"mode\":\"interp\",\"t\":5,"
                "\"ack\":true}",
                3.01),
        1);
    assert_int_equal(dt_last(t).code, MSG_ERR_STALE);
    assert_int_equal(t->st.stats.interp_dropped, 1);
    assert_int_equal(seen->n, 3);
    /* and the same stale update without ack: silent, and still no entry */
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"a\",\"q\":[0,1,0,0],\"seq\":3}", 4.0);
    assert_int_equal(seen->n, 3);
    assert_int_equal(t->st.taps.sent, 3);
    dt_free(t);
}

static void with_keys_a_forbidden_update_gives_no_entry(void **state)
{
    (void)state;
    struct dt *t = keyed();
    struct netaddr ops = dt_addr(7100), w = dt_addr(7101);
    assert_int_equal(send_signed(t, &ops, "{\"op\":\"subscribe\",\"tap\":true}", "ops", 1, 1.0), 1);
    assert_int_equal(send_signed(t, &w,
                                 "{\"op\":\"set\",\"name\":\"base\",\"q\":[1,0,0,0],\"ack\":true}",
                                 "arm", 1, 1.1),
                     1);
    assert_int_equal(dt_last(t).code, MSG_ERR_FORBIDDEN);
    /* anonymous may read but not write */
    assert_int_equal(dt_send(t, &w, "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[1,0,0,0]}", 1.2), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_FORBIDDEN);
    assert_int_equal(seen->n, 0);
    dt_free(t);
}

static void unsubscribe_ends_the_tap_and_its_entries(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL);
    struct netaddr tp = dt_addr(7200), s = dt_addr(7201);
    tap_at(t, &tp, "", 1.0);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0]}", 1.0);
    assert_int_equal(seen->n, 1);
    /* without its cookie: challenged, nothing ends */
    char forged[128] = "{\"op\":\"unsubscribe\"}";
    size_t n = msg_pad(forged, strlen(forged), sizeof forged - 1, MSG_PAD_MIN);
    forged[n] = '\0';
    assert_int_equal(dt_send(t, &tp, forged, 2.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_CHALLENGE);
    assert_int_equal(t->st.taps.n, 1);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"a\",\"q\":[0,1,0,0]}", 2.0);
    assert_int_equal(seen->n, 2);
    /* with it: acked, and no entry after */
    struct msg_reply r = send_with_cookie(t, &tp, "{\"op\":\"unsubscribe\"}", 3.0);
    assert_int_equal(r.op, MSG_REPLY_ACK);
    assert_int_equal(t->st.taps.n, 0);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0]}", 3.0);
    assert_int_equal(dt_send(t, &s, "{\"op\":\"delete\",\"name\":\"a\"}", 3.0), 1);
    assert_int_equal(seen->n, 2);
    /* again: still acked */
    assert_int_equal(send_with_cookie(t, &tp, "{\"op\":\"unsubscribe\"}", 3.0).op, MSG_REPLY_ACK);
    dt_free(t);
}

static void an_address_may_hold_a_tap_and_a_subscription_and_unsubscribe_ends_both(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL);
    struct netaddr a = dt_addr(7300), s = dt_addr(7301);
    assert_int_equal(send_with_cookie(t, &a, "{\"op\":\"subscribe\"}", 1.0).op,
                     MSG_REPLY_SUBSCRIBED);
    tap_at(t, &a, ",\"filter\":[\"arm/*\"]", 1.0);
    assert_int_equal(sub_count(&t->st.subs), 1);
    assert_int_equal(t->st.taps.n, 1);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"arm/x\",\"q\":[1,0,0,0],\"mode\":\"snap\"}", 1.1);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"base\",\"q\":[1,0,0,0],\"mode\":\"snap\"}", 1.1);
    assert_int_equal(seen->n, 1); /* the tap's filter */
    assert_string_equal(last_entry(seen).name, "arm/x");
    size_t from = t->sent.n;
    for (int k = 1; k <= 30; k++)
        dt_tick(t, 1.1 + k / 60.0, 1 / 60.0);
    bool base_framed = false; /* the frames carry every name */
    for (size_t i = from; i < t->sent.n; i++) {
        if (netaddr_equal(&t->sent.d[i].to, &a))
            base_framed |= strstr(t->sent.d[i].data, "\"base\"") != NULL;
    }
    assert_true(base_framed);
    assert_int_equal(send_with_cookie(t, &a, "{\"op\":\"unsubscribe\"}", 2.0).op, MSG_REPLY_ACK);
    assert_int_equal(sub_count(&t->st.subs), 0);
    assert_int_equal(t->st.taps.n, 0);
    dt_free(t);
}

static void a_tap_expires_at_the_first_tick_after_its_timeout_unless_renewed(void **state)
{
    (void)state;
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 0;
    cfg.sub_timeout_s = 2;
    struct dt *t = tapped(&cfg);
    struct netaddr a = dt_addr(7400), b = dt_addr(7401), s = dt_addr(7402);
    tap_at(t, &a, "", 1.0); /* until 3 */
    tap_at(t, &b, "", 1.0);
    tap_at(t, &b, "", 2.5); /* renewed: until 4.5 */
    dt_tick(t, 2.99, 0.01);
    assert_int_equal(t->st.taps.n, 2);
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"x\",\"q\":[1,0,0,0]}", 2.99);
    assert_int_equal(entries_to(seen, 0, &a), 1);
    dt_tick(t, 3.0, 0.01);
    assert_int_equal(t->st.taps.n, 1);
    assert_int_equal(t->st.stats.sub_expired, 1);
    size_t from = seen->n;
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"x\",\"q\":[0,1,0,0]}", 3.0);
    assert_int_equal(entries_to(seen, from, &a), 0);
    assert_int_equal(entries_to(seen, from, &b), 1);
    dt_tick(t, 4.5, 0.01);
    assert_int_equal(t->st.taps.n, 0);
    assert_int_equal(t->st.stats.sub_expired, 2);
    dt_free(t);
}

/* Keys the stats reply's tap counters. */
struct tap_stats {
    double taps, entries, dropped;
    int found;
};

static void on_stat(void *ctx, const char *key, double v)
{
    struct tap_stats *s = ctx;
    if (strcmp(key, "taps") == 0)
        s->taps = v, s->found++;
    else if (strcmp(key, "tap_entries") == 0)
        s->entries = v, s->found++;
    else if (strcmp(key, "tap_dropped") == 0)
        s->dropped = v, s->found++;
}

static struct tap_stats stats_of(struct dt *t, const struct netaddr *a, double now)
{
    struct tap_stats s = {0};
    assert_int_equal(send_with_cookie(t, a, "{\"op\":\"stats\"}", now).op, MSG_REPLY_STATS);
    const struct dt_datagram *d = dt_last_raw(t);
    struct msg_reply r;
    struct msg_reply_handlers h = {.ctx = &s, .stat = on_stat};
    assert_int_equal(msg_parse_reply(d->data, d->len, &r, &h, NULL), MSG_OK);
    assert_int_equal(s.found, 3);
    return s;
}

static void stats_count_taps_their_entries_and_their_drops(void **state)
{
    (void)state;
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 0;
    cfg.tap_rate = 2;
    struct dt *t = tapped(&cfg);
    struct netaddr a = dt_addr(7500), b = dt_addr(7501), s = dt_addr(7502);
    struct tap_stats st = stats_of(t, &s, 1.0);
    assert_true(st.taps == 0 && st.entries == 0 && st.dropped == 0);
    tap_at(t, &a, "", 1.0);
    tap_at(t, &b, "", 1.0);
    for (int i = 0; i < 3; i++)
        quietly(t, &s, "{\"op\":\"set\",\"name\":\"x\",\"q\":[1,0,0,0]}", 1.0);
    assert_int_equal(seen->n, 4); /* 2 each, 1 each lost */
    st = stats_of(t, &s, 1.0);
    assert_true(st.taps == 2);
    assert_true(st.entries == 4);
    assert_true(st.dropped == 2);
    /* a second later each tap hears of its loss */
    quietly(t, &s, "{\"op\":\"set\",\"name\":\"x\",\"q\":[0,1,0,0]}", 2.0);
    assert_int_equal(seen->n, 6);
    assert_int_equal(entry_at(seen, 4).entry.dropped, 1);
    assert_int_equal(entry_at(seen, 5).entry.dropped, 1);
    assert_int_equal(send_with_cookie(t, &a, "{\"op\":\"unsubscribe\"}", 2.0).op, MSG_REPLY_ACK);
    st = stats_of(t, &s, 2.0);
    assert_true(st.taps == 1);
    assert_true(st.entries == 6);
    assert_true(st.dropped == 2);
    dt_free(t);
}

static void a_reload_changes_the_tap_rate_at_once(void **state)
{
    (void)state;
    struct dt *t = tapped(NULL); /* 10000 a second */
    struct netaddr a = dt_addr(7600), s = dt_addr(7601);
    tap_at(t, &a, "", 1.0);
    struct config fresh = t->st.cfg;
    fresh.tap_rate = 2;
    assert_int_equal(state_apply_config(&t->st, &fresh), 1);
    assert_true(t->st.taps.rate == 2);
    for (int i = 0; i < 5; i++)
        quietly(t, &s, "{\"op\":\"set\",\"name\":\"x\",\"q\":[1,0,0,0]}", 1.0);
    assert_int_equal(seen->n, 2); /* the burst was cut to the new rate's */
    assert_int_equal(t->st.taps.dropped, 3);
    struct msg_reply r = send_with_cookie(t, &a, "{\"op\":\"subscribe\",\"tap\":true}", 1.0);
    assert_true(r.tap_rate == 2);
    dt_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        /* the table */
        cmocka_unit_test(a_subscribe_creates_a_tap_and_a_second_from_the_same_address_renews_it),
        cmocka_unit_test(the_ninth_address_is_refused_with_enospc_and_changes_nothing),
        cmocka_unit_test(unsubscribe_ends_a_tap_and_is_false_for_an_address_without_one),
        cmocka_unit_test(taps_expire_at_their_expiry_and_tap_expire_counts_them),
        cmocka_unit_test(closing_the_table_frees_every_taps_globs),
        cmocka_unit_test(a_tap_gets_only_the_names_its_filter_admits),
        cmocka_unit_test(the_read_permission_excludes_names_even_when_the_filter_admits_them),
        cmocka_unit_test(without_a_sink_nothing_is_sent_or_counted_as_sent),
        cmocka_unit_test(a_tap_over_its_rate_loses_entries_and_the_next_one_says_how_many),
        cmocka_unit_test(each_tap_has_its_own_budget_and_its_own_count_of_losses),
        cmocka_unit_test(rate_zero_means_no_limit),
        cmocka_unit_test(a_rate_below_one_a_second_still_sends),
        cmocka_unit_test(lowering_the_rate_caps_each_taps_burst),
        cmocka_unit_test(a_renewal_keeps_the_budget_and_the_losses_so_far),
        /* the request path */
        cmocka_unit_test(a_tap_subscribe_needs_a_cookie_and_is_answered_with_the_tap_fields),
        cmocka_unit_test(a_tap_takes_no_hz_space_or_velocity),
        cmocka_unit_test(a_ninth_tap_is_too_many_subscribers),
        cmocka_unit_test(with_keys_only_an_admin_key_may_tap),
        cmocka_unit_test(an_admin_tap_carries_only_what_its_key_may_read),
        cmocka_unit_test(an_admin_key_without_read_permission_sees_no_names),
        cmocka_unit_test(a_set_gives_one_entry_with_the_exact_pose_and_what_the_sender_sent),
        cmocka_unit_test(a_rotate_entry_carries_the_composed_target),
        cmocka_unit_test(each_item_of_a_batch_gives_its_own_entry),
        cmocka_unit_test(a_delete_gives_a_delete_entry),
        cmocka_unit_test(a_refused_update_gives_no_entry),
        cmocka_unit_test(with_keys_a_forbidden_update_gives_no_entry),
        cmocka_unit_test(unsubscribe_ends_the_tap_and_its_entries),
        cmocka_unit_test(an_address_may_hold_a_tap_and_a_subscription_and_unsubscribe_ends_both),
        cmocka_unit_test(a_tap_expires_at_the_first_tick_after_its_timeout_unless_renewed),
        cmocka_unit_test(stats_count_taps_their_entries_and_their_drops),
        cmocka_unit_test(a_reload_changes_the_tap_rate_at_once),
    };
    return cmocka_run_group_tests(tests, NULL, teardown_seen);
}
