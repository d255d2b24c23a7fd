/*
 * embree_rays: the rays of rayshade's benchmark, traced by Embree 3.
 *
 * Reads a triangle scene exported by `bench --embree` (a short text header,
 * then the triangles as little-endian f32), builds an Embree scene and
 * traces what rayshade traces for a matte scene lit by point lights at one
 * unjittered sample per pixel: an eye ray through every pixel with
 * rayshade's camera, and at each hit one occlusion ray toward every light
 * that faces the surface (rayshade casts none toward a light behind it).
 * The rays are traced on THREADS threads, one picture row at a time.
 *
 * Usage: embree_rays SCENE.tri THREADS
 * Prints one line: EMBREE-RESULT key=value ...
 *
 * Built only by `bench --embree`, and only where Embree 3's header and
 * library are installed; nothing else in the project needs it.
 */
#include <embree3/rtcore.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* rayshade's EPSILON (eye rays start past it) and SHADOW_EPSILON. */
#define EYE_EPSILON 1e-5
#define SHADOW_EPSILON 4e-5
#define FAR_AWAY 1e14
#define MAX_LIGHTS 16
#define MAX_CHECKS 16

typedef struct {
    double x, y, z;
} vec3;

static vec3 v3(double x, double y, double z) {
    vec3 v = {x, y, z};
    return v;
}
static vec3 add(vec3 a, vec3 b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static vec3 sub(vec3 a, vec3 b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static vec3 scale(vec3 a, double s) { return v3(a.x * s, a.y * s, a.z * s); }
static double dot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static vec3 cross(vec3 a, vec3 b) {
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static double length(vec3 a) { return sqrt(dot(a, a)); }
static vec3 normalized(vec3 a) {
    double l = length(a);
    return l < 1e-5 ? a : scale(a, 1.0 / l);
}

/* rayshade's pinhole camera (viewing.c): a corner ray and one-pixel steps. */
typedef struct {
    vec3 pos, firstray, scrnx, scrny;
} camera;

static int camera_new(camera *c, vec3 eyep, vec3 lookp, vec3 up, double hfov, double vfov,
                      int xres, int yres) {
    vec3 look = sub(lookp, eyep);
    double lookdist = length(look);
    if (lookdist < 1e-5)
        return 0;
    vec3 dir = scale(look, 1.0 / lookdist);
    vec3 i = cross(dir, up);
    if (length(i) < 1e-5)
        return 0;
    i = normalized(i);
    vec3 j = normalized(cross(i, dir));
    double mx = 2.0 * lookdist * tan(0.5 * hfov * M_PI / 180.0) / xres;
    double my = -(2.0 * lookdist * tan(0.5 * vfov * M_PI / 180.0) / yres);
    c->pos = eyep;
    c->scrnx = scale(i, mx);
    c->scrny = scale(j, my);
    c->firstray = sub(look, add(scale(c->scrny, 0.5 * yres), scale(c->scrnx, 0.5 * xres)));
    return 1;
}

/* The eye ray's direction at screen position (u, v), in pixels. */
static vec3 camera_dir(const camera *c, double u, double v) {
    return normalized(add(add(c->firstray, scale(c->scrnx, u)), scale(c->scrny, v)));
}

typedef struct {
    int xres, yres;
    camera cam;
    int nlights;
    vec3 lights[MAX_LIGHTS];
    RTCScene scene;
    /* The next row to trace, shared by the threads. */
    int next_row;
} job;

typedef struct {
    job *job;
    uint64_t eye, hits, shadow, occluded;
} worker;

static void *trace_rows(void *arg) {
    worker *w = arg;
    job *jb = w->job;
    struct RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    for (;;) {
        int y = __atomic_fetch_add(&jb->next_row, 1, __ATOMIC_RELAXED);
        if (y >= jb->yres)
            break;
        for (int x = 0; x < jb->xres; x++) {
            /* One unjittered sample per pixel sits at the pixel's corner,
             * as rayshade's sampler puts it (filter width 1). */
            vec3 d = camera_dir(&jb->cam, x - 0.5, y - 0.5);
            struct RTCRayHit rh;
            rh.ray.org_x = (float)jb->cam.pos.x;
            rh.ray.org_y = (float)jb->cam.pos.y;
            rh.ray.org_z = (float)jb->cam.pos.z;
            rh.ray.dir_x = (float)d.x;
            rh.ray.dir_y = (float)d.y;
            rh.ray.dir_z = (float)d.z;
            rh.ray.tnear = (float)EYE_EPSILON;
            rh.ray.tfar = (float)FAR_AWAY;
            rh.ray.time = 0.0f;
            rh.ray.mask = 0xffffffffu;
            rh.ray.id = 0;
            rh.ray.flags = 0;
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(jb->scene, &ctx, &rh);
            w->eye++;
            if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID)
                continue;
            w->hits++;
            vec3 p = add(jb->cam.pos, scale(d, rh.ray.tfar));
            vec3 n = v3(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
            if (dot(n, d) > 0.0)
                n = scale(n, -1.0);
            for (int k = 0; k < jb->nlights; k++) {
                vec3 l = sub(jb->lights[k], p);
                double dist = length(l);
                l = scale(l, 1.0 / dist);
                if (dot(n, l) <= 0.0)
                    continue;
                struct RTCRay r;
                r.org_x = (float)p.x;
                r.org_y = (float)p.y;
                r.org_z = (float)p.z;
                r.dir_x = (float)l.x;
                r.dir_y = (float)l.y;
                r.dir_z = (float)l.z;
                r.tnear = (float)SHADOW_EPSILON;
                r.tfar = (float)dist;
                r.time = 0.0f;
                r.mask = 0xffffffffu;
                r.id = 0;
                r.flags = 0;
                rtcOccluded1(jb->scene, &ctx, &r);
                w->shadow++;
                if (r.tfar == -INFINITY)
                    w->occluded++;
            }
        }
    }
    return NULL;
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

/* Peak resident memory of this process in kB (VmHWM), or -1. */
static long peak_kb(void) {
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long kb = -1;
    if (!f)
        return -1;
    while (fgets(line, sizeof line, f))
        if (sscanf(line, "VmHWM: %ld", &kb) == 1)
            break;
    fclose(f);
    return kb;
}

static void fail(const char *what, const char *detail) {
    fprintf(stderr, "embree_rays: %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
    exit(1);
}

static void on_embree_error(void *user, enum RTCError code, const char *msg) {
    (void)user;
    fprintf(stderr, "embree_rays: Embree error %d: %s\n", (int)code, msg ? msg : "");
    exit(1);
}

int main(int argc, char **argv) {
    if (argc != 3)
        fail("usage: embree_rays SCENE.tri THREADS", NULL);
    int threads = atoi(argv[2]);
    if (threads < 1 || threads > 1024)
        fail("THREADS must be 1 to 1024", argv[2]);
    double t0 = now();
    FILE *f = fopen(argv[1], "rb");
    if (!f)
        fail("cannot open", argv[1]);

    /* The header: keyword lines up to `triangles N`. */
    char line[512];
    int version = 0, xres = 0, yres = 0, nchecks = 0;
    long ntris = -1;
    vec3 eyep = {0}, lookp = {0}, up = {0};
    double hfov = 0, vfov = 0;
    double checks[MAX_CHECKS][5];
    job jb;
    memset(&jb, 0, sizeof jb);
    while (ntris < 0 && fgets(line, sizeof line, f)) {
        double a, b, c, d, e;
        if (sscanf(line, "rayshade-bench-rays %d", &version) == 1)
            continue;
        if (sscanf(line, "resolution %d %d", &xres, &yres) == 2)
            continue;
        if (sscanf(line, "eyep %lf %lf %lf", &a, &b, &c) == 3) {
            eyep = v3(a, b, c);
            continue;
        }
        if (sscanf(line, "lookp %lf %lf %lf", &a, &b, &c) == 3) {
            lookp = v3(a, b, c);
            continue;
        }
        if (sscanf(line, "up %lf %lf %lf", &a, &b, &c) == 3) {
            up = v3(a, b, c);
            continue;
        }
        if (sscanf(line, "fov %lf %lf", &hfov, &vfov) == 2)
            continue;
        if (sscanf(line, "light %lf %lf %lf", &a, &b, &c) == 3) {
            if (jb.nlights == MAX_LIGHTS)
                fail("too many lights", NULL);
            jb.lights[jb.nlights++] = v3(a, b, c);
            continue;
        }
        if (sscanf(line, "check %lf %lf %lf %lf %lf", &a, &b, &c, &d, &e) == 5) {
            if (nchecks == MAX_CHECKS)
                fail("too many checks", NULL);
            double *k = checks[nchecks++];
            k[0] = a, k[1] = b, k[2] = c, k[3] = d, k[4] = e;
            continue;
        }
        if (sscanf(line, "triangles %ld", &ntris) == 1)
            continue;
        fail("unknown header line", line);
    }
    if (version != 1 || xres <= 0 || yres <= 0 || ntris <= 0 || hfov <= 0 || vfov <= 0)
        fail("not a complete scene header", argv[1]);
    if (!camera_new(&jb.cam, eyep, lookp, up, hfov, vfov, xres, yres))
        fail("degenerate camera", NULL);
    /* The exporter wrote a few eye-ray directions from rayshade's own
     * camera: this one must agree, or the rays would not be the same. */
    for (int k = 0; k < nchecks; k++) {
        vec3 d = camera_dir(&jb.cam, checks[k][0], checks[k][1]);
        vec3 want = v3(checks[k][2], checks[k][3], checks[k][4]);
        if (length(sub(d, want)) > 1e-9)
            fail("the camera disagrees with rayshade's", NULL);
    }
    jb.xres = xres;
    jb.yres = yres;

    char config[64];
    snprintf(config, sizeof config, "threads=%d", threads);
    RTCDevice device = rtcNewDevice(config);
    if (!device)
        fail("cannot create an Embree device", NULL);
    rtcSetDeviceErrorFunction(device, on_embree_error, NULL);
    RTCScene scene = rtcNewScene(device);
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    /* The file's vertices go straight into Embree's buffer: three of its
     * own per triangle, as the rayshade scene has them. */
    float *verts = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                           3 * sizeof(float), 3 * (size_t)ntris);
    unsigned *tri_index = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                              3 * sizeof(unsigned), (size_t)ntris);
    if (fread(verts, sizeof(float), 9 * (size_t)ntris, f) != 9 * (size_t)ntris)
        fail("the file ends before its triangles", argv[1]);
    fclose(f);
    for (size_t k = 0; k < 3 * (size_t)ntris; k++)
        tri_index[k] = (unsigned)k;
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    double t1 = now();
    rtcCommitScene(scene);
    double t2 = now();
    jb.scene = scene;

    worker ws[1024];
    pthread_t ids[1024];
    for (int k = 0; k < threads; k++) {
        memset(&ws[k], 0, sizeof ws[k]);
        ws[k].job = &jb;
    }
    for (int k = 1; k < threads; k++)
        if (pthread_create(&ids[k], NULL, trace_rows, &ws[k]) != 0)
            fail("cannot start a thread", NULL);
    trace_rows(&ws[0]);
    for (int k = 1; k < threads; k++)
        pthread_join(ids[k], NULL);
    double t3 = now();

    uint64_t eye = 0, hits = 0, shadow = 0, occluded = 0;
    for (int k = 0; k < threads; k++) {
        eye += ws[k].eye;
        hits += ws[k].hits;
        shadow += ws[k].shadow;
        occluded += ws[k].occluded;
    }
    long peak = peak_kb();
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
    printf("EMBREE-RESULT version=%s threads=%d tris=%ld load=%.6f build=%.6f trace=%.6f "
           "eye=%llu hits=%llu shadow=%llu occluded=%llu peak_kb=%ld total=%.6f\n",
           RTC_VERSION_STRING, threads, ntris, t1 - t0, t2 - t1, t3 - t2,
           (unsigned long long)eye, (unsigned long long)hits, (unsigned long long)shadow,
           (unsigned long long)occluded, peak, now() - t0);
    return 0;
}
