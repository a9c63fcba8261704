/* tests/unit/daemon/test_handle.c: the request path (daemon/handle.h) through its reply
 * interface, with time passed in: the amplification budget on every reply (the malformed table
 * and every op), challenges and cookies, the order in which errors shrink to fit, list paging
 * across the scan bound, the rate limit, and a transport that proves addresses itself. */
#include "daemontest.h"

#include <uv.h>

#include "../malformed_table.h"
#include "interp.h"

/* Every reply to addr since reply index `from` is at most 3 times len. */
static void assert_within_budget(const struct dt *t, size_t from, size_t len)
{
    for (size_t i = from; i < t->replies.n; i++) {
        if (t->replies.d[i].len > MSG_AMPLIFICATION * len)
            fail_msg("a %zu-byte reply to a %zu-byte request: %s", t->replies.d[i].len, len,
                     t->replies.d[i].data);
    }
}

/* Creates one object at the identity. */
static void add_object(struct dt *t, const char *name)
{
    struct netaddr a = dt_addr(1);
    char req[160];
    snprintf(req, sizeof req, "{\"op\":\"set\",\"name\":\"%s\",\"q\":[1,0,0,0]}", name);
    assert_int_equal(dt_send(t, &a, req, 0.0), 0);
    assert_non_null(store_find(&t->st.store, name, strlen(name)));
}

/* Creates n objects at the identity: prefix and the number, zero-padded to width digits. */
static void add_objects(struct dt *t, int n, const char *prefix, int width)
{
    for (int i = 0; i < n; i++) {
        char name[MSG_NAME_MAX + 1];
        snprintf(name, sizeof name, "%s%0*d", prefix, width, i);
        add_object(t, name);
    }
    assert_int_equal(store_count(&t->st.store), (uint32_t)n);
}

static void every_reply_to_an_unproven_address_stays_within_three_times_its_request(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    add_objects(t, 50, "obj/", 2);
    static const char *const valid[] = {
        "{\"op\":\"ping\"}",
        "{\"op\":\"ping\",\"id\":\"a-rather-long-request-id-here\"}",
        "{\"op\":\"get\",\"name\":\"obj/01\"}",
        "{\"op\":\"get\",\"name\":\"obj/01\",\"id\":1,\"pad\":\"xxxxxxxxxxxxxxxxxxxxxxxx\"}",
        "{\"op\":\"get\",\"name\":\"none\"}",
        "{\"op\":\"list\"}",
        "{\"op\":\"list\",\"filter\":\"obj/1*\"}",
        "{\"op\":\"stats\"}",
        "{\"op\":\"subscribe\"}",
        ("{\"op\":\"subscribe\",\"pad\":"
         "\"xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx\"}"),
        "{\"op\":\"unsubscribe\"}",
        "{\"op\":\"set\",\"name\":\"n\",\"q\":[1,0,0,0],\"ack\":true,\"seq\":4294967295,\"id\":1}",
        "{\"op\":\"set\",\"name\":\"obj/02\",\"q\":[1,0,0,0],\"ack\":true,\"seq\":0}",
        "{\"op\":\"rotate\",\"name\":\"obj/03\",\"rotvec\":[0,0,1],\"ack\":true}",
        "{\"op\":\"delete\",\"name\":\"obj/04\"}",
        "{\"op\":\"delete\",\"name\":\"none\",\"id\":\"xyz\"}",
        "{\"op\":\"get\",\"name\":\"obj/05\",\"cookie\":\"00112233445566778899aabbccddeeff\"}",
    };
    uint16_t port = 1000;
    size_t replies = 0;
    for (size_t i = 0; i < sizeof valid / sizeof valid[0]; i++) {
        struct netaddr a = dt_addr(port++);
        size_t from = t->replies.n;
        replies += dt_send(t, &a, valid[i], 1.0);
        assert_within_budget(t, from, strlen(valid[i]));
    }
    struct table_case *cases;
    size_t n = load_table(&cases);
    for (size_t i = 0; i < n; i++) {
        struct netaddr a = dt_addr(port++);
        size_t from = t->replies.n;
        handle_datagram(&t->st, &t->sink, &a, cases[i].bytes, cases[i].len, 1.0);
        replies += t->replies.n - from;
        assert_within_budget(t, from, cases[i].len);
    }
    free_table(cases, n);
    assert_true(replies > n / 2); /* most of them are answered, so the check is not vacuous */
    assert_true(t->st.stats.challenges > 0 && t->st.stats.suppressed > 0);
    dt_free(t);
}

static void a_large_answer_is_a_challenge_and_the_cookie_unlocks_it(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr a = dt_addr(5000);
    assert_int_equal(
        dt_send(t, &a, "{\"op\":\"set\",\"name\":\"arm/wrist\",\"rotvec\":[0.1,0.2,0.3]}", 0), 0);
    const char *get = "{\"op\":\"get\",\"name\":\"arm/wrist\",\"id\":2}";
    assert_int_equal(dt_send(t, &a, get, 1.0), 1);
    struct msg_reply r = dt_last(t);
    assert_int_equal(r.op, MSG_REPLY_CHALLENGE);
    assert_string_equal(r.id.text, "2");
    assert_int_equal(t->st.stats.challenges, 1);
    char cookie[MSG_COOKIE_HEX_MAX + 1], with[256];
    memcpy(cookie, r.cookie, r.cookie_len + 1);
    snprintf(with, sizeof with,
             "{\"op\":\"get\",\"name\":\"arm/wrist\",\"id\":3,\"cookie\":\"%s\"}", cookie);
    assert_int_equal(dt_send(t, &a, with, 2.0), 1);
    r = dt_last(t);
    assert_int_equal(r.op, MSG_REPLY_OBJECT);
    assert_string_equal(r.name, "arm/wrist");
    assert_true(dt_last_raw(t)->len > MSG_AMPLIFICATION * strlen(get));
    /* The same cookie from another port proves nothing, and an answer bigger than the budget is
     * then refused as bad_cookie (an answer that fits goes out anyway: it needs no proof). */
    char stats[256];
    snprintf(stats, sizeof stats, "{\"op\":\"stats\",\"cookie\":\"%s\"}", cookie);
    struct netaddr b = dt_addr(5001);
    assert_int_equal(dt_send(t, &b, stats, 2.0), 1);
    r = dt_last(t);
    assert_int_equal(r.op, MSG_REPLY_ERROR);
    assert_int_equal(r.code, MSG_ERR_BAD_COOKIE);
    assert_int_equal(dt_send(t, &a, stats, 2.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_STATS);
    /* ...and it expires after two windows. */
    assert_int_equal(dt_send(t, &a, stats, 2.0 + 2 * COOKIE_WINDOW_S), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_BAD_COOKIE);
    dt_free(t);
}

static void a_subscribe_is_challenged_even_when_its_answer_would_fit(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr a = dt_addr(6000);
    char big[1100] = "{\"op\":\"subscribe\"}";
    size_t n = msg_pad(big, strlen(big), sizeof big - 1, 1000);
    big[n] = '\0';
    assert_int_equal(dt_send(t, &a, big, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_CHALLENGE);
    assert_int_equal(sub_count(&t->st.subs), 0);
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[200];
    dt_cookie(t, &a, 1.0, cookie);
    snprintf(req, sizeof req, "{\"op\":\"subscribe\",\"cookie\":\"%s\"}", cookie);
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_SUBSCRIBED);
    assert_int_equal(sub_count(&t->st.subs), 1);
    dt_free(t);
}

/* The error the daemon would send for missing_field with this id, in its three sizes. */
static size_t error_form(char *buf, size_t cap, const struct msg_id *id, int form)
{
    return msg_encode_error(buf, cap, MSG_ERR_MISSING_FIELD, form == 0 ? "op is required" : NULL,
                            form == 2 ? NULL : id);
}

/* For requests of every size around the thresholds: the full error if it fits 3x, else
 * without its detail, else without its id, else nothing (counted as suppressed). */
static void errors_shrink_detail_first_then_the_id_then_to_nothing(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    int seen[4] = {0, 0, 0, 0}; /* full, no detail, bare, nothing */
    uint16_t port = 7000;
    for (int digits = 1; digits <= 12; digits++) {
        for (int pad = -1; pad <= 40; pad++) {
            char idtext[16], req[128];
            snprintf(idtext, sizeof idtext, "%.*s", digits, "123456789012");
            if (pad < 0)
                snprintf(req, sizeof req, "{\"id\":%s}", idtext);
            else
                snprintf(req, sizeof req, "{\"id\":%s,\"p\":\"%.*s\"}", idtext, pad,
                         "xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx");
            struct msg_id id = {.len = (uint8_t)digits};
            memcpy(id.text, idtext, (size_t)digits + 1);
            size_t budget = MSG_AMPLIFICATION * strlen(req);
            char want[256];
            int form = 0;
            size_t wn = 0;
            for (; form < 3; form++) {
                wn = error_form(want, sizeof want, &id, form);
                if (wn <= budget)
                    break;
            }
            struct netaddr a = dt_addr(port++);
            uint64_t suppressed = t->st.stats.suppressed;
            size_t got = dt_send(t, &a, req, 1.0);
            seen[form]++;
            if (form == 3) {
                assert_int_equal(got, 0);
                assert_int_equal(t->st.stats.suppressed, suppressed + 1);
            } else {
                assert_int_equal(got, 1);
                assert_int_equal(dt_last_raw(t)->len, wn);
                assert_memory_equal(dt_last_raw(t)->data, want, wn);
            }
        }
    }
    for (int i = 0; i < 4; i++)
        assert_true(seen[i] > 0); /* every size was reached */
    assert_int_equal(t->st.stats.rejected[MSG_ERR_MISSING_FIELD], 12 * 42);
    dt_free(t);
}

/* Collects the names of one names reply. */
struct names {
    size_t n;
    char (*v)[MSG_NAME_MAX + 1];
};

static void on_name(void *ctx, const char *name, size_t len)
{
    struct names *ns = ctx;
    memcpy(ns->v[ns->n], name, len);
    ns->v[ns->n++][len] = '\0';
}

static void list_pages_visit_every_matching_name_once_examining_at_most_the_bound(void **state)
{
    (void)state;
    enum { N = 5000 };
    struct dt *t = dt_new(NULL);
    add_objects(t, N, "o/", 4);
    struct netaddr a = dt_addr(8000);
    char cookie[MSG_COOKIE_HEX_MAX + 1];
    dt_cookie(t, &a, 1.0, cookie);
    static char names[N][MSG_NAME_MAX + 1];
    struct names ns = {0, names};
    static int count[N];
    memset(count, 0, sizeof count);
    char after[MSG_NAME_MAX + 1] = "";
    int pages = 0;
    for (bool more = true; more; pages++) {
        char req[256];
        if (after[0])
            snprintf(
                req, sizeof req,
                "{\"op\":\"list\",\"filter\":\"o/???[05]\",\"after\":\"%s\",\"cookie\":\"%s\"}",
                after, cookie);
        else
            snprintf(req, sizeof req,
                     "{\"op\":\"list\",\"filter\":\"o/???[05]\",\"cookie\":\"%s\"}", cookie);
        uint32_t start = 0;
        if (after[0])
            start = store_find(&t->st.store, after, strlen(after))->index + 1;
        assert_int_equal(dt_send(t, &a, req, 1.0), 1);
        const struct dt_datagram *d = dt_last_raw(t);
        assert_true(d->len <= t->st.cfg.payload_size);
        struct msg_reply r;
        struct msg_reply_handlers h = {.ctx = &ns, .name = on_name};
        assert_int_equal(msg_parse_reply(d->data, d->len, &r, &h, NULL), MSG_OK);
        assert_int_equal(r.op, MSG_REPLY_NAMES);
        more = r.more;
        if (more) {
            uint32_t next = store_find(&t->st.store, r.next, r.next_len)->index;
            assert_true(next - start < HANDLE_LIST_SCAN_MAX); /* the bound held */
            memcpy(after, r.next, r.next_len + 1);
        }
        assert_true(pages < 100);
    }
    for (size_t i = 0; i < ns.n; i++)
        count[atoi(ns.v[i] + 2)]++;
    for (int i = 0; i < N; i++)
        assert_int_equal(count[i], i % 5 == 0 ? 1 : 0); /* ???[05]: every fifth, once */
    assert_true(pages >= N / HANDLE_LIST_SCAN_MAX);
    /* A cursor that no longer exists: unknown_name, start again. */
    char req[256];
    snprintf(req, sizeof req, "{\"op\":\"list\",\"after\":\"gone\",\"cookie\":\"%s\"}", cookie);
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_UNKNOWN_NAME);
    dt_free(t);
}

static void the_rate_limit_drops_and_answers_at_most_once_a_second(void **state)
{
    (void)state;
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 2; /* a burst of 2, then 2 a second */
    struct dt *t = dt_new(&cfg);
    struct netaddr a = dt_addr(9000);
    const char *ping = "{\"op\":\"ping\",\"id\":1}";
    size_t pongs = 0, errors = 0;
    for (int i = 0; i < 10; i++) {
        if (dt_send(t, &a, ping, 0.0) == 1) {
            struct msg_reply r = dt_last(t);
            pongs += r.op == MSG_REPLY_PONG;
            if (r.op == MSG_REPLY_ERROR) {
                assert_int_equal(r.code, MSG_ERR_RATE_LIMITED);
                assert_int_equal(r.id.len, 0); /* not parsed: no id */
                errors++;
            }
        }
    }
    assert_int_equal(pongs, 2);
    assert_int_equal(errors, 1);
    assert_int_equal(t->st.stats.rate_limited, 8);
    assert_int_equal(dt_send(t, &a, ping, 0.6), 1); /* 1.2 tokens back */
    assert_int_equal(dt_last(t).op, MSG_REPLY_PONG);
    assert_int_equal(dt_send(t, &a, ping, 0.7), 0); /* over again, error sent < 1 s ago */
    assert_int_equal(dt_send(t, &a, ping, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_PONG);
    dt_free(t);
}

static void a_proven_transport_is_answered_in_full_without_a_cookie(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    t->sink.proven = true;
    add_object(t, "cam");
    struct netaddr a = dt_addr(9100);
    assert_int_equal(dt_send(t, &a, "{\"op\":\"get\",\"name\":\"cam\"}", 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_OBJECT);
    assert_int_equal(dt_send(t, &a, "{\"op\":\"subscribe\"}", 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_SUBSCRIBED);
    assert_int_equal(dt_send(t, &a, "{}", 1.0), 1); /* even an error bigger than 3x goes */
    assert_int_equal(dt_last(t).code, MSG_ERR_MISSING_FIELD);
    assert_int_equal(t->st.stats.challenges, 0);
    dt_free(t);
}

/* Sends a set of "s" with seq and t at daemon time now; returns the reply's code (MSG_OK for
 * an ack). */
static enum msg_err set_seq_t(struct dt *t, const struct netaddr *a, const char *mode, uint32_t seq,
                              double st, double now)
{
    char req[256];
    snprintf(req, sizeof req,
             "{\"op\":\"set\",\"name\":\"s\",\"q\":[1,0,0,%g],\"seq\":%u,\"t\":%.17g,"
             "\"mode\":\"%s\",\"ack\":true}",
             st, (unsigned)seq, st, mode);
    assert_int_equal(dt_send(t, a, req, now), 1);
    struct msg_reply r = dt_last(t);
    return r.op == MSG_REPLY_ACK ? MSG_OK : r.code;
}

static void an_interp_sample_late_but_ahead_of_the_render_time_is_inserted(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL); /* --interp-delay-ms 100 */
    struct netaddr a = dt_addr(9201);
    assert_int_equal(set_seq_t(t, &a, "interp", 1, 0.000, 10.000), MSG_OK);
    assert_int_equal(set_seq_t(t, &a, "interp", 3, 0.066, 10.066), MSG_OK);
    /* seq 2 overtaken on the way: its time (10.033) is still ahead of the render time 9.970 */
    assert_int_equal(set_seq_t(t, &a, "interp", 2, 0.033, 10.070), MSG_OK);
    assert_int_equal(t->st.stats.late_samples, 1);
    assert_int_equal(t->st.stats.stale, 0);
    assert_int_equal(t->st.stats.seq_resyncs, 0); /* a late sample is no new counter */
    struct store_object *o = store_find(&t->st.store, "s", 1);
    const struct interp_history *h = store_history(&t->st.store, o);
    assert_int_equal(interp_count(h), 3);
    assert_true(h->s[0].t < h->s[1].t && h->s[1].t < h->s[2].t); /* in time order */
    assert_true(h->s[1].q.z > 0.03 && h->s[1].q.z < 0.04);       /* the late one, in place */
    /* a repeat of a late one is a duplicate sample; of the newest, stale; behind rt, stale */
    assert_int_equal(set_seq_t(t, &a, "interp", 2, 0.033, 10.071), MSG_ERR_STALE);
    assert_int_equal(set_seq_t(t, &a, "interp", 3, 0.066, 10.072), MSG_ERR_STALE);
    assert_int_equal(set_seq_t(t, &a, "interp", 2, -0.2, 10.073), MSG_ERR_STALE);
    assert_int_equal(t->st.stats.late_samples, 1);
    /* the newest seq stayed the reference: 4 is newer than 3 */
    assert_int_equal(set_seq_t(t, &a, "interp", 4, 0.1, 10.100), MSG_OK);
    /* the rule is interp's: in follow an older seq is stale as ever, and so is a rotate */
    assert_int_equal(set_seq_t(t, &a, "follow", 3, 0.09, 10.101), MSG_ERR_STALE);
    assert_int_equal(dt_send(t, &a,
                             "{\"op\":\"rotate\",\"name\":\"s\",\"q\":[1,0,0,0],\"seq\":3,"
                             "\"t\":0.09,\"ack\":true}",
                             10.102),
                     1);
    assert_int_equal(dt_last(t).code, MSG_ERR_STALE);
    assert_int_equal(t->st.stats.late_samples, 1);
    dt_free(t);
}

static void updates_are_acked_only_when_asked_and_stale_ones_likewise(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr a = dt_addr(9200);
    assert_int_equal(dt_send(t, &a, "{\"op\":\"set\",\"name\":\"s\",\"q\":[1,0,0,0],\"seq\":5}", 1),
                     0);
    assert_int_equal(dt_send(t, &a, "{\"op\":\"set\",\"name\":\"s\",\"q\":[0,1,0,0],\"seq\":5}", 1),
                     0); /* stale, not asked: silent */
    assert_int_equal(t->st.stats.stale, 1);
    assert_int_equal(t->st.stats.rejected[MSG_ERR_STALE], 1);
    assert_int_equal(
        dt_send(t, &a, "{\"op\":\"set\",\"name\":\"s\",\"q\":[0,1,0,0],\"seq\":5,\"ack\":true}", 1),
        1);
    assert_int_equal(dt_last(t).code, MSG_ERR_STALE);
    assert_int_equal(
        dt_send(t, &a, "{\"op\":\"set\",\"name\":\"s\",\"q\":[0,1,0,0],\"seq\":6,\"ack\":true}", 1),
        1);
    struct msg_reply r = dt_last(t);
    assert_int_equal(r.op, MSG_REPLY_ACK);
    assert_true(r.has_seq && r.seq == 6);
    assert_int_equal(t->st.stats.updates_set, 2);
    dt_free(t);
}

static void the_object_limit_is_too_many_objects_and_leaves_nothing_behind(void **state)
{
    (void)state;
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 0;
    cfg.max_objects = 2;
    struct dt *t = dt_new(&cfg);
    add_objects(t, 2, "k", 1);
    struct netaddr a = dt_addr(9300);
    assert_int_equal(dt_send(t, &a, "{\"op\":\"set\",\"name\":\"k9\",\"q\":[1,0,0,0]}", 1), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_TOO_MANY_OBJECTS);
    assert_int_equal(store_count(&t->st.store), 2);
    dt_free(t);
}

/* A list's scan grows with the store: an unproven address gets a challenge before any of it,
 * even when the names would fit its budget (before, the scan ran and then the reply was sized). */
static void a_list_from_an_unproven_address_is_challenged_before_any_work(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    add_objects(t, 20, "x/", 2);
    struct netaddr a = dt_addr(9400);
    char big[1200] = "{\"op\":\"list\",\"filter\":\"x/*\"}";
    size_t n = msg_pad(big, strlen(big), sizeof big - 1, 1000);
    big[n] = '\0';
    assert_int_equal(dt_send(t, &a, big, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_CHALLENGE);
    assert_int_equal(t->st.stats.challenges, 1);
    dt_free(t);
}

static void unsubscribe_without_a_cookie_is_challenged_and_ends_nothing(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr a = dt_addr(9500);
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[200];
    dt_cookie(t, &a, 1.0, cookie);
    snprintf(req, sizeof req, "{\"op\":\"subscribe\",\"cookie\":\"%s\"}", cookie);
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    assert_int_equal(sub_count(&t->st.subs), 1);
    /* A forger who knows the subscriber's address but not its cookie. */
    char forged[128] = "{\"op\":\"unsubscribe\"}";
    size_t n = msg_pad(forged, strlen(forged), sizeof forged - 1, MSG_PAD_MIN);
    forged[n] = '\0';
    assert_int_equal(dt_send(t, &a, forged, 2.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_CHALLENGE); /* to the subscriber, not the forger */
    assert_int_equal(sub_count(&t->st.subs), 1);
    assert_int_equal(dt_send(t, &a, "{\"op\":\"unsubscribe\"}", 2.0), 0); /* too small: nothing */
    assert_int_equal(sub_count(&t->st.subs), 1);
    snprintf(req, sizeof req, "{\"op\":\"unsubscribe\",\"cookie\":\"%s\"}", cookie);
    assert_int_equal(dt_send(t, &a, req, 2.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_ACK);
    assert_int_equal(sub_count(&t->st.subs), 0);
    dt_free(t);
}

/* Sends set seq s of object "victim" from a; returns true if it was applied (updates grew). */
static bool set_seq(struct dt *t, const struct netaddr *a, uint32_t s, double now)
{
    char req[160];
    uint64_t before = t->st.stats.updates_set;
    snprintf(req, sizeof req, "{\"op\":\"set\",\"name\":\"victim\",\"q\":[1,0,0,0],\"seq\":%u}",
             (unsigned)s);
    dt_send(t, a, req, now);
    return t->st.stats.updates_set > before;
}

/* "seq":2147483648 from the sender's address used to make every later update of the sender
 * stale until its counter caught up (2^31 updates); now a far jump costs STORE_SEQ_RESYNC - 1,
 * and a short one at most its size, STORE_SEQ_RESYNC_GAP + STORE_SEQ_RESYNC. */
static void a_forged_seq_costs_a_sender_at_most_a_few_updates(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr a = dt_addr(9600);
    uint32_t s = 1;
    for (; s <= 5; s++)
        assert_true(set_seq(t, &a, s, 1.0));
    assert_true(set_seq(t, &a, 2147483648u, 1.0)); /* the forgery, from a's address */
    int lost = 0;
    for (int i = 0; i < 20; i++, s++)
        lost += !set_seq(t, &a, s, 1.0);
    assert_true(lost <= STORE_SEQ_RESYNC - 1);
    assert_int_equal(t->st.stats.seq_resyncs, 1);
    /* A jump just past the gap, and one within it. */
    assert_true(set_seq(t, &a, s + STORE_SEQ_RESYNC_GAP + 1, 1.0));
    lost = 0;
    for (int i = 0; i < 20; i++, s++)
        lost += !set_seq(t, &a, s, 1.0);
    assert_true(lost <= STORE_SEQ_RESYNC_GAP + STORE_SEQ_RESYNC);
    /* Reordering within the gap stays simply stale, and never rolls the counter back. */
    uint32_t newest = s - 1;
    for (uint32_t k = 1; k <= STORE_SEQ_RESYNC_GAP; k++)
        assert_false(set_seq(t, &a, newest - k, 1.0));
    assert_true(set_seq(t, &a, newest + 1, 1.0));
    dt_free(t);
}

/* The source's clock offset, as the request path would map a sender time. */
static double mapped(struct dt *t, const struct netaddr *a, double sender_t, double now)
{
    struct source *src = source_lookup_or_add(&t->st.sources, a, now);
    return clock_map(&src->clock, sender_t, now);
}

/* "t":1e300 used to drive the offset to -1e300 and make the sender's interp samples drop for
 * 4 s; now a time that far from the sender's clock is not learnt from. */
static void a_forged_sender_time_does_not_move_the_senders_clock(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr a = dt_addr(9700);
    char req[200];
    for (int k = 0; k < 10; k++) { /* sender clock = daemon clock - 100 */
        double now = 100.0 + 0.01 * k;
        snprintf(req, sizeof req, "{\"op\":\"set\",\"name\":\"c\",\"q\":[1,0,0,0],\"t\":%.17g}",
                 now - 100.0);
        dt_send(t, &a, req, now);
    }
    assert_true(fabs(mapped(t, &a, 0.2, 100.2) - 100.2) < 1e-9);
    dt_send(t, &a, "{\"op\":\"set\",\"name\":\"c\",\"q\":[1,0,0,0],\"t\":1e300}", 100.2);
    dt_send(t, &a, "{\"op\":\"set\",\"name\":\"c\",\"q\":[1,0,0,0],\"t\":0.9}", 100.2);
    assert_int_equal(t->st.stats.t_refused, 2); /* 1e300, and 0.7 s ahead of the clock */
    assert_true(fabs(mapped(t, &a, 0.21, 100.21) - 100.21) < 1e-9); /* unmoved */
    dt_free(t);
}

/* Even a proven address pays for a list's glob steps up front: a few of the worst a second,
 * then rate_limited (before the scan), and the budget refills. */
static void lists_spend_a_per_address_work_budget(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    add_objects(t, HANDLE_LIST_SCAN_MAX + 100, "w/", 5);
    struct netaddr a = dt_addr(9800);
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[4096], filter[3000] = "[";
    dt_cookie(t, &a, 1.0, cookie);
    for (int i = 0; i < MSG_FILTER_MAX; i++) {
        char g[80];
        snprintf(g, sizeof g, "%s\"*?*?*?*?*?*?*?*?*?*?*%c\"", i ? "," : "", 'a' + i);
        strcat(filter, g);
    }
    strcat(filter, "]");
    snprintf(req, sizeof req, "{\"op\":\"list\",\"filter\":%s,\"cookie\":\"%s\"}", filter, cookie);
    double worst = (double)HANDLE_LIST_SCAN_MAX * MSG_FILTER_MAX * MSG_NAME_MAX;
    int answered = 0;
    for (int i = 0; i < 10; i++) {
        assert_int_equal(dt_send(t, &a, req, 1.0), 1);
        struct msg_reply r = dt_last(t);
        if (r.op == MSG_REPLY_NAMES)
            answered++;
        else
            assert_int_equal(r.code, MSG_ERR_RATE_LIMITED);
    }
    assert_int_equal(answered, (int)(SOURCE_WORK_STEPS_PER_S / worst));
    assert_int_equal(dt_send(t, &a, req, 2.0), 1); /* a second later: the budget is back */
    assert_int_equal(dt_last(t).op, MSG_REPLY_NAMES);
    /* A list without a filter matches no glob and costs nothing. */
    snprintf(req, sizeof req, "{\"op\":\"list\",\"cookie\":\"%s\"}", cookie);
    for (int i = 0; i < 20; i++) {
        assert_int_equal(dt_send(t, &a, req, 2.0), 1);
        assert_int_equal(dt_last(t).op, MSG_REPLY_NAMES);
    }
    dt_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(lists_spend_a_per_address_work_budget),
        cmocka_unit_test(a_list_from_an_unproven_address_is_challenged_before_any_work),
        cmocka_unit_test(unsubscribe_without_a_cookie_is_challenged_and_ends_nothing),
        cmocka_unit_test(a_forged_seq_costs_a_sender_at_most_a_few_updates),
        cmocka_unit_test(a_forged_sender_time_does_not_move_the_senders_clock),
        cmocka_unit_test(every_reply_to_an_unproven_address_stays_within_three_times_its_request),
        cmocka_unit_test(a_large_answer_is_a_challenge_and_the_cookie_unlocks_it),
        cmocka_unit_test(a_subscribe_is_challenged_even_when_its_answer_would_fit),
        cmocka_unit_test(errors_shrink_detail_first_then_the_id_then_to_nothing),
        cmocka_unit_test(list_pages_visit_every_matching_name_once_examining_at_most_the_bound),
        cmocka_unit_test(the_rate_limit_drops_and_answers_at_most_once_a_second),
        cmocka_unit_test(a_proven_transport_is_answered_in_full_without_a_cookie),
        cmocka_unit_test(updates_are_acked_only_when_asked_and_stale_ones_likewise),
        cmocka_unit_test(an_interp_sample_late_but_ahead_of_the_render_time_is_inserted),
        cmocka_unit_test(the_object_limit_is_too_many_objects_and_leaves_nothing_behind),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
