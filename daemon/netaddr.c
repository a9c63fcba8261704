/* daemon/netaddr.c: network addresses and their canonical bytes (see netaddr.h). */
#include "netaddr.h"

#include <stdio.h>
#include <string.h>
#include <uv.h>

int netaddr_set(struct netaddr *a, const struct sockaddr *sa)
{
    memset(a, 0, sizeof *a);
    if (sa == NULL)
        return UV_EAFNOSUPPORT;
    uint8_t *k = a->key.b;
    uint16_t family = (uint16_t)sa->sa_family;
    if (sa->sa_family == AF_INET) {
        memcpy(&a->u.in4, sa, sizeof a->u.in4);
        a->len = sizeof a->u.in4;
        memcpy(k + 2, &a->u.in4.sin_port, 2);
        memcpy(k + 8, &a->u.in4.sin_addr, 4);
    } else if (sa->sa_family == AF_INET6) {
        memcpy(&a->u.in6, sa, sizeof a->u.in6);
        a->len = sizeof a->u.in6;
        memcpy(k + 2, &a->u.in6.sin6_port, 2);
        memcpy(k + 4, &a->u.in6.sin6_scope_id, 4);
        memcpy(k + 8, &a->u.in6.sin6_addr, 16);
    } else {
        return UV_EAFNOSUPPORT;
    }
    memcpy(k, &family, 2);
    return 0;
}

int netaddr_set_conn(struct netaddr *a, const struct sockaddr *peer, uint32_t conn)
{
    int rc = netaddr_set(a, peer);
    if (rc != 0)
        return rc;
    uint16_t family = NETADDR_CONN_FAMILY;
    memcpy(a->key.b, &family, 2);
    memcpy(a->key.b + 4, &conn, 4); /* the scope's place: a TCP peer's scope adds nothing */
    a->len = 0;
    return 0;
}

bool netaddr_is_conn(const struct netaddr *a)
{
    uint16_t family;
    memcpy(&family, a->key.b, 2);
    return family == NETADDR_CONN_FAMILY;
}

uint32_t netaddr_conn(const struct netaddr *a)
{
    uint32_t conn;
    memcpy(&conn, a->key.b + 4, 4);
    return conn;
}

bool netaddr_key_equal(const struct netaddr_key *a, const struct netaddr_key *b)
{
    return memcmp(a->b, b->b, sizeof a->b) == 0;
}

bool netaddr_equal(const struct netaddr *a, const struct netaddr *b)
{
    return netaddr_key_equal(&a->key, &b->key);
}

uint16_t netaddr_port(const struct netaddr *a)
{
    return ntohs(a->u.sa.sa_family == AF_INET6 ? a->u.in6.sin6_port : a->u.in4.sin_port);
}

size_t netaddr_format_host(const struct netaddr *a, char *buf, size_t cap)
{
    char ip[INET6_ADDRSTRLEN] = "?";
    int n;
    if (a->u.sa.sa_family == AF_INET6) {
        uv_ip6_name(&a->u.in6, ip, sizeof ip);
        n = snprintf(buf, cap, "[%s]", ip);
    } else {
        if (a->u.sa.sa_family == AF_INET)
            uv_ip4_name(&a->u.in4, ip, sizeof ip);
        n = snprintf(buf, cap, "%s", ip);
    }
    if (n < 0)
        return 0;
    return (size_t)n < cap ? (size_t)n : cap - 1;
}

size_t netaddr_format(const struct netaddr *a, char *buf, size_t cap)
{
    size_t n = 0;
    if (netaddr_is_conn(a) && cap > 3) {
        memcpy(buf, "ws:", 3);
        n = 3;
    }
    n += netaddr_format_host(a, buf + n, cap - n);
    int m = snprintf(buf + n, cap - n, ":%u", (unsigned)netaddr_port(a));
    if (m < 0)
        return n;
    n += (size_t)m;
    return n < cap ? n : cap - 1;
}
