/* tests/unit/daemon/test_merge.c: the federation's conflict rule (daemon/merge.h) between
 * daemons without NATS: each one's records are captured as they are published and handed to the
 * others in orders the test chooses, down to a random interleaving of three daemons that must
 * end bit for bit in the same state. */
#include "daemontest.h"

#include "fedrec.h"
#include "merge.h"
#include "store.h"

/* All daemons of a test share one time base: federation time = BASE_US + daemon clock. */
#define BASE_US UINT64_C(1765800000000000)
#define OUTBOX  8192

struct node {
    struct dt *t;
    struct fedrec out[OUTBOX]; /* what it published, in order */
    size_t n_out;
};

static void capture(void *ctx, const struct fedrec *r)
{
    struct node *n = ctx;
    assert_true(n->n_out < OUTBOX);
    /* every record goes through the wire format, as it would through NATS */
    char buf[FEDREC_MAX];
    size_t len = fedrec_encode(buf, sizeof buf, r);
    assert_true(len > 0);
    const char *why = NULL;
    assert_true(fedrec_decode(buf, len, &n->out[n->n_out], &why));
    n->n_out++;
}

static struct node *node_new(uint64_t origin)
{
    struct node *n = calloc(1, sizeof *n);
    assert_non_null(n);
    n->t = dt_new(NULL);
    assert_int_equal(merge_init(&n->t->st.merge, origin, (int64_t)BASE_US, capture, n), 0);
    return n;
}

static void node_free(struct node *n)
{
    dt_free(n->t);
    free(n);
}

/* A request from a proven address of n at now; expects no error reply. */
static void say(struct node *n, const char *req, double now)
{
    struct netaddr a = dt_addr(7);
    n->t->sink.proven = true;
    size_t before = n->t->replies.n;
    dt_send(n->t, &a, req, now);
    n->t->sink.proven = false;
    for (size_t i = before; i < n->t->replies.n; i++)
        assert_null(strstr(n->t->replies.d[i].data, "\"error\""));
}

/* Hands every record `from` published since *sent to `to`, at now. */
static void deliver(struct node *from, size_t *sent, struct node *to, double now)
{
    for (; *sent < from->n_out; (*sent)++)
        (void)merge_remote(&to->t->st, &from->out[*sent], now);
    merge_flush(&to->t->st); /* as fed.c does after each batch */
}

static struct store_object *find(struct node *n, const char *name)
{
    return store_find(&n->t->st.store, name, strlen(name));
}

/* Same target, bit for bit, the same parent and mode, and the same stamp. */
static void assert_same_object(struct node *a, struct node *b, const char *name)
{
    struct store_object *x = find(a, name), *y = find(b, name);
    assert_non_null(x);
    assert_non_null(y);
    assert_memory_equal(&x->target, &y->target, sizeof x->target);
    assert_memory_equal(&x->target_p, &y->target_p, sizeof x->target_p);
    assert_int_equal(x->has_p, y->has_p);
    assert_int_equal(x->mode, y->mode);
    assert_string_equal(x->parent ? x->parent->name : "", y->parent ? y->parent->name : "");
    assert_int_equal(x->stamp_us, y->stamp_us);
    assert_int_equal(x->stamp_origin, y->stamp_origin);
}

static void a_local_update_publishes_its_composed_target_once(void **state)
{
    (void)state;
    struct node *a = node_new(1), *b = node_new(2);
    say(a, "{\"op\":\"set\",\"name\":\"arm\",\"q\":[1,0,0,0],\"p\":[1,2,3],\"mode\":\"snap\"}",
        1.0);
    say(a, "{\"op\":\"rotate\",\"name\":\"arm\",\"axis\":[0,0,1],\"angle\":0.5}", 1.5);
    assert_int_equal(a->n_out, 2);
    const struct fedrec *r = &a->out[1];
    assert_string_equal(r->name, "arm");
    assert_false(r->deleted);
    assert_memory_equal(&r->q, &find(a, "arm")->target,
                        sizeof r->q); /* a rotate travels as a set */
    assert_true(r->has_p && r->p.x == 1 && r->p.y == 2 && r->p.z == 3);
    assert_int_equal(r->mode, MSG_MODE_SNAP);
    assert_int_equal(r->origin, 1);
    assert_int_equal(r->oseq, 2);
    assert_int_equal(r->stamp_us, BASE_US + 1500000);
    size_t sent = 0;
    deliver(a, &sent, b, 1.6);
    assert_same_object(a, b, "arm");
    assert_int_equal(b->n_out, 0); /* a remote record is never published again */
    assert_int_equal(b->t->st.stats.fed.applied, 2);
    node_free(a);
    node_free(b);
}

static void concurrent_writes_resolve_to_the_highest_stamp_everywhere(void **state)
{
    (void)state;
    struct node *a = node_new(5), *b = node_new(9);
    /* the same microsecond on both: the higher origin id (9, b) wins on both */
    say(a, "{\"op\":\"set\",\"name\":\"x\",\"q\":[0,1,0,0]}", 2.0);
    say(b, "{\"op\":\"set\",\"name\":\"x\",\"q\":[0,0,1,0]}", 2.0);
    size_t sa = 0, sb = 0;
    deliver(a, &sa, b, 2.1);
    deliver(b, &sb, a, 2.1);
    assert_same_object(a, b, "x");
    assert_true(find(a, "x")->target.y == 1);
    assert_int_equal(b->t->st.stats.fed.older, 1);
    /* later wins over a higher origin */
    say(a, "{\"op\":\"set\",\"name\":\"x\",\"q\":[0,0,0,1]}", 3.0);
    say(b, "{\"op\":\"set\",\"name\":\"x\",\"q\":[1,0,0,0]}", 2.9);
    deliver(b, &sb, a, 3.1); /* the older one first this time */
    deliver(a, &sa, b, 3.1);
    assert_same_object(a, b, "x");
    assert_true(find(b, "x")->target.z == 1);
    node_free(a);
    node_free(b);
}

/* A daemon whose clock is behind still makes its own update newer than what it has seen. */
static void a_local_update_after_a_future_stamp_goes_one_microsecond_past_it(void **state)
{
    (void)state;
    struct node *a = node_new(1), *b = node_new(2);
    say(b, "{\"op\":\"set\",\"name\":\"x\",\"q\":[0,1,0,0]}", 10.0);
    size_t sb = 0, sa = 0;
    deliver(b, &sb, a, 5.0); /* a's clock is 5 s behind */
    say(a, "{\"op\":\"set\",\"name\":\"x\",\"q\":[0,0,1,0]}", 5.0);
    assert_int_equal(a->out[0].stamp_us, BASE_US + 10000000 + 1);
    deliver(a, &sa, b, 10.1);
    assert_same_object(a, b, "x");
    assert_true(find(b, "x")->target.y == 1);
    node_free(a);
    node_free(b);
}

static void a_delete_is_a_tombstone_that_older_records_cannot_undo(void **state)
{
    (void)state;
    struct node *a = node_new(1), *b = node_new(2), *c = node_new(3);
    say(a, "{\"op\":\"set\",\"name\":\"x\",\"q\":[1,0,0,0]}", 1.0);
    say(c, "{\"op\":\"set\",\"name\":\"x\",\"q\":[0,1,0,0]}", 1.5); /* concurrent, older */
    say(a, "{\"op\":\"delete\",\"name\":\"x\"}", 2.0);
    assert_true(a->out[1].deleted);
    size_t sa = 0, sc = 0;
    deliver(a, &sa, b, 2.1);
    assert_null(find(b, "x"));
    deliver(c, &sc, b, 2.2); /* c's set arrives after the delete: it stays deleted */
    assert_null(find(b, "x"));
    assert_int_equal(b->t->st.stats.fed.older, 1);
    sa = 0;
    deliver(a, &sa, c, 2.2);
    assert_null(find(c, "x"));
    /* a new object under the name beats the delete, even from a clock behind it */
    say(b, "{\"op\":\"set\",\"name\":\"x\",\"q\":[0,0,0,1]}", 1.0);
    assert_true(b->out[0].stamp_us > a->out[1].stamp_us);
    size_t sb = 0;
    deliver(b, &sb, a, 2.5);
    assert_same_object(a, b, "x");
    node_free(a);
    node_free(b);
    node_free(c);
}

static void a_child_before_its_parent_makes_the_parent_and_attaches(void **state)
{
    (void)state;
    struct node *a = node_new(1), *b = node_new(2);
    say(a, "{\"op\":\"set\",\"name\":\"base\",\"q\":[1,0,0,0],\"p\":[0,0,1]}", 1.0);
    say(a,
        "{\"op\":\"set\",\"name\":\"base/arm\",\"q\":[0,1,0,0],\"p\":[1,0,0],\"parent\":"
        "\"base\"}",
        1.1);
    (void)merge_remote(&b->t->st, &a->out[1], 1.2); /* the child first, as a resync may */
    assert_non_null(find(b, "base"));
    assert_string_equal(find(b, "base/arm")->parent->name, "base");
    (void)merge_remote(&b->t->st, &a->out[0], 1.2);
    assert_same_object(a, b, "base");
    assert_same_object(a, b, "base/arm");
    node_free(a);
    node_free(b);
}

static void only_the_daemon_that_made_an_object_publishes_its_expiry(void **state)
{
    (void)state;
    struct config c;
    config_defaults(&c);
    c.rate_limit = 0;
    c.object_ttl_s = 1;
    struct node *a = node_new(1), *b = node_new(2);
    dt_free(a->t);
    dt_free(b->t);
    a->t = dt_new(&c);
    b->t = dt_new(&c);
    assert_int_equal(merge_init(&a->t->st.merge, 1, (int64_t)BASE_US, capture, a), 0);
    assert_int_equal(merge_init(&b->t->st.merge, 2, (int64_t)BASE_US, capture, b), 0);
    say(a, "{\"op\":\"set\",\"name\":\"x\",\"q\":[1,0,0,0]}", 1.0);
    size_t sa = 0;
    deliver(a, &sa, b, 1.0);
    tick_run(&a->t->st, &a->t->arena, &a->t->frames, 2.5, 1.5);
    tick_run(&b->t->st, &b->t->arena, &b->t->frames, 2.5, 1.5);
    assert_null(find(a, "x"));
    assert_null(find(b, "x"));
    assert_int_equal(a->n_out, 2);
    assert_true(a->out[1].deleted);
    assert_int_equal(b->n_out, 0);
    node_free(a);
    node_free(b);
}

static void republish_sends_only_this_daemons_objects_under_their_stamps(void **state)
{
    (void)state;
    struct node *a = node_new(1), *b = node_new(2);
    say(a, "{\"op\":\"set\",\"name\":\"mine\",\"q\":[1,0,0,0]}", 1.0);
    say(b, "{\"op\":\"set\",\"name\":\"theirs\",\"q\":[1,0,0,0]}", 1.0);
    size_t sb = 0;
    deliver(b, &sb, a, 1.1);
    assert_true(merge_republish(&a->t->st, find(a, "mine")));
    assert_false(merge_republish(&a->t->st, find(a, "theirs")));
    assert_int_equal(a->n_out, 2);
    assert_int_equal(a->out[1].stamp_us, a->out[0].stamp_us);
    assert_memory_equal(&a->out[1].q, &a->out[0].q, sizeof a->out[0].q);
    node_free(a);
    node_free(b);
}

/* The bucket as JetStream keeps it: the last record to arrive for each name, whatever its stamp.
 * A record reaches it before any daemon, as the server stores before it forwards. */
struct bucket {
    struct fedrec last[8];
    const char *const *names;
    size_t sent[3];
};

static void to_bucket(struct bucket *b, int j, const struct node *from)
{
    for (; b->sent[j] < from->n_out; b->sent[j]++) {
        const struct fedrec *r = &from->out[b->sent[j]];
        size_t i = 0;
        while (strcmp(b->names[i], r->name) != 0)
            i++;
        b->last[i] = *r;
    }
}

/* Three daemons, random sets, rotates, moves and deletes of a few names, each record delivered to
 * the others at a random later moment, and to the bucket before: once everything is delivered,
 * all three hold the same objects, bit for bit, and a fourth that reads only the bucket does
 * too. */
static void three_daemons_converge_whatever_the_order_of_delivery(void **state)
{
    (void)state;
    enum { N = 3, STEPS = 600 };
    static const char *const names[] = {"a", "b", "c", "a/x", "b/y"};
    struct rng rng = {0x5eed};
    for (int round = 0; round < 20; round++) {
        struct node *d[N];
        size_t sent[N][N] = {{0}};
        struct bucket b = {.names = names};
        for (int i = 0; i < N; i++)
            d[i] = node_new((uint64_t)(i + 1) * 1000 + (uint64_t)round);
        double now = 1.0;
        for (int s = 0; s < STEPS; s++) {
            int i = (int)(rng_next(&rng) % N);
            const char *name = names[rng_next(&rng) % 5];
            char req[256];
            switch (rng_next(&rng) % 6) {
            case 0:
                snprintf(req, sizeof req, "{\"op\":\"delete\",\"name\":\"%s\"}", name);
                break;
            case 1:
                snprintf(req, sizeof req,
                         "{\"op\":\"rotate\",\"name\":\"%s\",\"axis\":[0,1,0],\"angle\":%.3f}",
                         name, (double)(rng_next(&rng) % 1000) / 300);
                break;
            case 2:
                snprintf(req, sizeof req, "{\"op\":\"set\",\"name\":\"%s\",\"parent\":%s}", name,
                         strchr(name, '/') ? "null" : "\"c\"");
                break;
            default:
                snprintf(req, sizeof req,
                         "{\"op\":\"set\",\"name\":\"%s\",\"q\":[%.4f,0.3,0,0],\"p\":[%d,0,0]}",
                         name, (double)(rng_next(&rng) % 1000) / 100 - 5,
                         (int)(rng_next(&rng) % 9));
            }
            struct netaddr from = dt_addr(7);
            d[i]->t->sink.proven = true;
            dt_send(d[i]->t, &from, req, now); /* unknown names and cycles are refused: fine */
            int j = (int)(rng_next(&rng) % N);
            int k = (int)(rng_next(&rng) % N);
            if (rng_next(&rng) % 4 == 0)
                to_bucket(&b, j, d[j]);
            if (j != k && rng_next(&rng) % 3 == 0) {
                to_bucket(&b, j, d[j]);
                deliver(d[j], &sent[j][k], d[k], now);
            }
            now += (double)(rng_next(&rng) % 3) * 1e-6; /* often the same microsecond */
        }
        for (bool quiet = false; !quiet;) { /* until nobody has anything more to say */
            quiet = true;
            for (int j = 0; j < N; j++)
                for (int k = 0; k < N; k++)
                    if (j != k && sent[j][k] < d[j]->n_out) {
                        quiet = false;
                        to_bucket(&b, j, d[j]);
                        deliver(d[j], &sent[j][k], d[k], now);
                    }
        }
        struct node *late = node_new(99);
        for (size_t n = 0; n < 5; n++)
            if (b.last[n].name_len > 0)
                (void)merge_remote(&late->t->st, &b.last[n], now);
        for (size_t n = 0; n < 5; n++) { /* the bucket holds the newest of every name */
            struct store_object *o = find(d[0], names[n]);
            if (o == NULL)
                assert_true(b.last[n].name_len == 0 || b.last[n].deleted);
            else
                assert_true(b.last[n].stamp_us == o->stamp_us &&
                            b.last[n].origin == o->stamp_origin);
        }
        d[N - 1] = (node_free(d[N - 1]), late); /* the late one stands in for the third */
        for (int i = 1; i < N; i++) {
            assert_int_equal(store_count(&d[i]->t->st.store), store_count(&d[0]->t->st.store));
            for (size_t n = 0; n < 5; n++) {
                if (find(d[0], names[n]) == NULL)
                    assert_null(find(d[i], names[n]));
                else
                    assert_same_object(d[0], d[i], names[n]);
            }
        }
        for (int i = 0; i < N; i++)
            node_free(d[i]);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_local_update_publishes_its_composed_target_once),
        cmocka_unit_test(concurrent_writes_resolve_to_the_highest_stamp_everywhere),
        cmocka_unit_test(a_local_update_after_a_future_stamp_goes_one_microsecond_past_it),
        cmocka_unit_test(a_delete_is_a_tombstone_that_older_records_cannot_undo),
        cmocka_unit_test(a_child_before_its_parent_makes_the_parent_and_attaches),
        cmocka_unit_test(only_the_daemon_that_made_an_object_publishes_its_expiry),
        cmocka_unit_test(republish_sends_only_this_daemons_objects_under_their_stamps),
        cmocka_unit_test(three_daemons_converge_whatever_the_order_of_delivery),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
