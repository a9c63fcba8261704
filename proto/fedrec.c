/* proto/fedrec.c: the federation record's encoder and decoder, and the name <-> subject key
 * mapping (see fedrec.h). Records come from other daemons, not from clients, but they are
 * checked as strictly as requests: a bad one is dropped and counted, never applied. */
#include "fedrec.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <string.h>

#include "jsonw.h"

/* ---- Encoding ------------------------------------------------------------------------ */

static void put_exact(struct jw *w, double v)
{
    char t[NUMFMT_MAX];
    jw_raw(w, t, numfmt_exact(t, v));
}

static void put_field(struct jw *w, const char *key)
{
    jw_lit(w, ",\"");
    jw_lit(w, key);
    jw_lit(w, "\":");
}

static void put_setting(struct jw *w, const char *key, enum msg_setting s, double ms)
{
    if (s == MSG_SETTING_VALUE) {
        put_field(w, key);
        put_exact(w, ms);
    } else if (s == MSG_SETTING_AUTO) {
        put_field(w, key);
        jw_lit(w, "\"auto\"");
    }
}

static void put_pose(struct jw *w, const struct fedrec *r)
{
    put_field(w, "q");
    jw_lit(w, "[");
    const double q[4] = {r->q.w, r->q.x, r->q.y, r->q.z};
    for (int i = 0; i < 4; i++) {
        if (i > 0)
            jw_lit(w, ",");
        put_exact(w, q[i]);
    }
    jw_lit(w, "]");
    if (r->has_p) {
        put_field(w, "p");
        jw_lit(w, "[");
        put_exact(w, r->p.x);
        jw_lit(w, ",");
        put_exact(w, r->p.y);
        jw_lit(w, ",");
        put_exact(w, r->p.z);
        jw_lit(w, "]");
    }
    if (r->parent_len > 0) {
        put_field(w, "parent");
        jw_str(w, r->parent, r->parent_len);
    }
    put_field(w, "mode");
    jw_str(w, msg_mode_name(r->mode), strlen(msg_mode_name(r->mode)));
    if (r->teleport)
        jw_lit(w, ",\"teleport\":true");
    put_setting(w, "tau_ms", r->smoothing.tau, r->smoothing.tau_ms);
    put_setting(w, "delay_ms", r->smoothing.delay, r->smoothing.delay_ms);
    put_field(w, "t");
    jw_u64(w, r->t_us);
}

size_t fedrec_encode(char *buf, size_t cap, const struct fedrec *r)
{
    struct jw w;
    jw_init(&w, buf, cap);
    jw_lit(&w, "{\"v\":" MSG_STR(FEDREC_VERSION) ",\"name\":");
    jw_str(&w, r->name, r->name_len);
    if (r->deleted)
        jw_lit(&w, ",\"deleted\":true");
    else
        put_pose(&w, r);
    put_field(&w, "ft");
    jw_u64(&w, r->stamp_us);
    put_field(&w, "origin");
    jw_u64(&w, r->origin);
    put_field(&w, "oseq");
    jw_u64(&w, r->oseq);
    jw_lit(&w, "}");
    return jw_done(&w);
}

/* ---- Decoding ------------------------------------------------------------------------ */

enum field {
    F_V,
    F_NAME,
    F_DELETED,
    F_Q,
    F_P,
    F_PARENT,
    F_MODE,
    F_TELEPORT,
    F_TAU,
    F_DELAY,
    F_T,
    F_FT,
    F_ORIGIN,
    F_OSEQ,
    F_COUNT
};

static const char *const field_names[F_COUNT] = {"v",      "name", "deleted",  "q",      "p",
                                                 "parent", "mode", "teleport", "tau_ms", "delay_ms",
                                                 "t",      "ft",   "origin",   "oseq"};

/* Every member of obj into f[] by name; false for an unknown or a repeated one. */
static bool collect(const cJSON *obj, const cJSON *f[F_COUNT], const char **why)
{
    memset(f, 0, sizeof(const cJSON *) * F_COUNT);
    for (const cJSON *m = obj->child; m != NULL; m = m->next) {
        int i = 0;
        while (i < F_COUNT && strcmp(m->string, field_names[i]) != 0)
            i++;
        if (i == F_COUNT) {
            *why = "unknown field";
            return false;
        }
        if (f[i] != NULL) {
            *why = "repeated field";
            return false;
        }
        f[i] = m;
    }
    return true;
}

/* An integer in [0, limit) exactly. */
static bool get_count(const cJSON *j, uint64_t limit, uint64_t *out)
{
    if (j == NULL || !cJSON_IsNumber(j) || !(j->valuedouble >= 0) ||
        j->valuedouble >= (double)limit || j->valuedouble != floor(j->valuedouble))
        return false;
    *out = (uint64_t)j->valuedouble;
    return true;
}

static bool get_name(const cJSON *j, char *dst, size_t *len)
{
    if (j == NULL || !cJSON_IsString(j))
        return false;
    size_t n = strlen(j->valuestring);
    if (!msg_name_valid(j->valuestring, n))
        return false;
    memcpy(dst, j->valuestring, n + 1);
    *len = n;
    return true;
}

/* n finite numbers of the array j into out. */
static bool get_numbers(const cJSON *j, int n, double *out)
{
    if (!cJSON_IsArray(j))
        return false;
    int i = 0;
    for (const cJSON *e = j->child; e != NULL; e = e->next, i++) {
        if (i == n || !cJSON_IsNumber(e) || !isfinite(e->valuedouble))
            return false;
        out[i] = e->valuedouble;
    }
    return i == n;
}

static bool get_setting(const cJSON *j, double max, bool auto_ok, enum msg_setting *s, double *ms)
{
    if (j == NULL) {
        *s = MSG_SETTING_DAEMON;
        return true;
    }
    if (auto_ok && cJSON_IsString(j) && strcmp(j->valuestring, "auto") == 0) {
        *s = MSG_SETTING_AUTO;
        return true;
    }
    if (!cJSON_IsNumber(j) || !(j->valuedouble >= 0) || j->valuedouble > max)
        return false;
    *s = MSG_SETTING_VALUE;
    *ms = j->valuedouble;
    return true;
}

static bool get_quat(const cJSON *j, quat *q)
{
    double c[4];
    if (!get_numbers(j, 4, c))
        return false;
    quat v = {c[0], c[1], c[2], c[3]};
    double n = sqrt(v.w * v.w + v.x * v.x + v.y * v.y + v.z * v.z);
    if (!(fabs(n - 1.0) <= 1e-6))
        return false;
    if (fabs(n - 1.0) <= 1e-12) { /* the origin's own target, bit for bit: kept so */
        *q = v;
        return true;
    }
    return quat_normalize(v, q);
}

static bool get_mode(const cJSON *j, enum msg_mode *mode)
{
    return cJSON_IsString(j) && msg_mode_from_name(j->valuestring, strlen(j->valuestring), mode) &&
           *mode != MSG_MODE_DEFAULT;
}

/* The pose fields of a record that is not a tombstone. */
static bool get_pose(const cJSON *const f[F_COUNT], struct fedrec *r, const char **why)
{
    double p[3];
    *why = "bad q";
    if (!get_quat(f[F_Q], &r->q))
        return false;
    *why = "bad p";
    r->has_p = f[F_P] != NULL;
    if (r->has_p) {
        if (!get_numbers(f[F_P], 3, p))
            return false;
        r->p = (vec3){p[0], p[1], p[2]};
    }
    *why = "bad parent";
    if (f[F_PARENT] != NULL && !get_name(f[F_PARENT], r->parent, &r->parent_len))
        return false;
    *why = "bad mode";
    if (!get_mode(f[F_MODE], &r->mode))
        return false;
    *why = "bad teleport";
    if (f[F_TELEPORT] != NULL && !cJSON_IsBool(f[F_TELEPORT]))
        return false;
    r->teleport = cJSON_IsTrue(f[F_TELEPORT]);
    *why = "bad tau_ms or delay_ms";
    if (!get_setting(f[F_TAU], MSG_TAU_MS_MAX, false, &r->smoothing.tau, &r->smoothing.tau_ms) ||
        !get_setting(f[F_DELAY], MSG_DELAY_MS_MAX, true, &r->smoothing.delay,
                     &r->smoothing.delay_ms))
        return false;
    *why = "bad t";
    return get_count(f[F_T], FEDREC_TIME_LIMIT, &r->t_us);
}

/* A tombstone carries no pose. */
static bool no_pose(const cJSON *const f[F_COUNT])
{
    for (int i = F_Q; i <= F_T; i++)
        if (f[i] != NULL)
            return false;
    return true;
}

static bool decode_object(const cJSON *root, struct fedrec *r, const char **why)
{
    const cJSON *f[F_COUNT];
    if (!cJSON_IsObject(root)) {
        *why = "not an object";
        return false;
    }
    if (!collect(root, f, why))
        return false;
    uint64_t v;
    *why = "bad or missing v";
    if (!get_count(f[F_V], FEDREC_TIME_LIMIT, &v) || v != FEDREC_VERSION)
        return false;
    *why = "bad or missing name";
    if (!get_name(f[F_NAME], r->name, &r->name_len))
        return false;
    *why = "bad ft, origin or oseq";
    if (!get_count(f[F_FT], FEDREC_TIME_LIMIT, &r->stamp_us) ||
        !get_count(f[F_ORIGIN], FEDREC_ORIGIN_LIMIT, &r->origin) ||
        !get_count(f[F_OSEQ], FEDREC_TIME_LIMIT, &r->oseq))
        return false;
    if (f[F_DELETED] != NULL) {
        *why = "a tombstone is \"deleted\":true and no pose";
        r->deleted = true;
        return cJSON_IsTrue(f[F_DELETED]) && no_pose(f);
    }
    return get_pose(f, r, why);
}

bool fedrec_decode(const char *buf, size_t len, struct fedrec *r, const char **why)
{
    memset(r, 0, sizeof *r);
    const char *end = NULL;
    cJSON *root = cJSON_ParseWithLengthOpts(buf, len, &end, false);
    if (root == NULL || end != buf + len) {
        cJSON_Delete(root);
        *why = "not JSON";
        return false;
    }
    bool ok = decode_object(root, r, why);
    cJSON_Delete(root);
    return ok;
}

/* ---- Names and subject keys ---------------------------------------------------------- */

static bool key_plain(unsigned char c)
{
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
}

size_t fedrec_key_of(const char *name, size_t len, char *key)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t n = 0;
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)name[i];
        bool separator =
            c == '/' && i > 0 && i + 1 < len && name[i - 1] != '/' && name[i + 1] != '/';
        if (separator) {
            key[n++] = '.';
        } else if (key_plain(c)) {
            key[n++] = (char)c;
        } else {
            key[n++] = '=';
            key[n++] = hex[c >> 4];
            key[n++] = hex[c & 15];
        }
    }
    key[n] = '\0';
    return n;
}

static int hex_value(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

size_t fedrec_name_of(const char *key, size_t len, char *name)
{
    size_t n = 0;
    for (size_t i = 0; i < len; i++) {
        if (n == MSG_NAME_MAX)
            return 0;
        if (key[i] == '.') {
            name[n++] = '/';
        } else if (key[i] == '=') {
            int hi = i + 2 < len ? hex_value(key[i + 1]) : -1;
            int lo = hi >= 0 ? hex_value(key[i + 2]) : -1;
            if (lo < 0)
                return 0;
            name[n++] = (char)(hi * 16 + lo);
            i += 2;
        } else {
            name[n++] = key[i];
        }
    }
    name[n] = '\0';
    /* Only the key fedrec_key_of makes of a valid name: one key per name, one name per key. */
    char again[FEDREC_KEY_MAX + 1];
    if (n == 0 || !msg_name_valid(name, n) || fedrec_key_of(name, n, again) != len ||
        memcmp(again, key, len) != 0)
        return 0;
    return n;
}
