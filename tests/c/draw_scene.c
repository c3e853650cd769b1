/*
 * draw_scene.c: draws a scene through OSMesa with nothing but the constants of a header that
 * `calib export --format c` wrote (tests/test_export.py). C89, and valid C++.
 *
 * usage: draw_scene GEOMETRY.txt OUT.rgba    (compile with -I<folder of lighting.h>)
 *
 * GEOMETRY.txt, whitespace-separated, as the test writes it:
 *   width height smooth(1|0) srgb(1|0)
 *   background r g b
 *   projection (16 numbers, column-major, for glLoadMatrixd)
 *   modelview  (16 numbers: the viewing matrix, gluLookAt's)
 *   P N                             number of primitives, of vertices in all
 *   P times: material mode count    material: enum calib_material value; mode 0 GL_TRIANGLES,
 *            count x (px py pz nx ny nz)                                   1 GL_POLYGON
 * OUT.rgba: width x height RGBA bytes, bottom row first (as OSMesa stores them).
 *
 * srgb 1: the scene has framebuffer_srgb, and the header's calib_apply_lights() enables
 * GL_FRAMEBUFFER_SRGB. OSMesa's own buffer is not sRGB-capable, so the program draws into a
 * framebuffer object with a GL_SRGB8_ALPHA8 color and a 24-bit depth renderbuffer (GL 3.0
 * entry points through OSMesaGetProcAddress) and reads it back with glReadPixels.
 *
 * The GL state mirrors model/opengl.py: depth test GL_LESS against a cleared depth of 1,
 * GL_NORMALIZE, no culling, no dithering, client vertex arrays of doubles; the header's
 * calib_apply_lights() is called with the viewing matrix current and
 * calib_apply_material(GL_FRONT_AND_BACK, m) once per material run.
 * (Vertex arrays, as model/opengl.py draws: Mesa 22.3's llvmpipe was seen to light back faces
 * of glBegin/glEnd immediate-mode primitives differently under two-sided lighting with a
 * distinct back material, which GL says cannot depend on how vertices are specified.)
 */
#include <stdio.h>
#include <stdlib.h>
#include <GL/osmesa.h>
#include "lighting.h"

static int read_doubles(FILE *in, double *out, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        if (fscanf(in, "%lf", &out[i]) != 1) {
            return 0;
        }
    }
    return 1;
}

static int fail(const char *what)
{
    fprintf(stderr, "draw_scene: %s\n", what);
    return 1;
}

/* GL 3.0 framebuffer objects (the tokens, where <GL/gl.h> predates them) */
#ifndef GL_FRAMEBUFFER
#define GL_FRAMEBUFFER 0x8D40
#endif
#ifndef GL_RENDERBUFFER
#define GL_RENDERBUFFER 0x8D41
#endif
#ifndef GL_COLOR_ATTACHMENT0
#define GL_COLOR_ATTACHMENT0 0x8CE0
#endif
#ifndef GL_DEPTH_ATTACHMENT
#define GL_DEPTH_ATTACHMENT 0x8D00
#endif
#ifndef GL_FRAMEBUFFER_COMPLETE
#define GL_FRAMEBUFFER_COMPLETE 0x8CD5
#endif
#ifndef GL_SRGB8_ALPHA8
#define GL_SRGB8_ALPHA8 0x8C43
#endif
#ifndef GL_DEPTH_COMPONENT24
#define GL_DEPTH_COMPONENT24 0x81A6
#endif
#ifndef GL_FRAMEBUFFER_SRGB
#define GL_FRAMEBUFFER_SRGB 0x8DB9
#endif
typedef void (GLAPIENTRY *gen_fn)(GLsizei, GLuint *);
typedef void (GLAPIENTRY *bind_fn)(GLenum, GLuint);
typedef void (GLAPIENTRY *storage_fn)(GLenum, GLenum, GLsizei, GLsizei);
typedef void (GLAPIENTRY *attach_fn)(GLenum, GLenum, GLenum, GLuint);
typedef GLenum (GLAPIENTRY *status_fn)(GLenum);

/* An entry point, as the generic function pointer type that casts to any other */
static void (*proc(const char *name))(void)
{
    return (void (*)(void)) OSMesaGetProcAddress(name);
}

/* Bind a framebuffer object with a GL_SRGB8_ALPHA8 color and a 24-bit depth renderbuffer of
 * width x height; 0 where this OpenGL cannot make one. */
static int bind_srgb_framebuffer(int width, int height)
{
    gen_fn gen_framebuffers = (gen_fn) proc("glGenFramebuffers");
    bind_fn bind_framebuffer = (bind_fn) proc("glBindFramebuffer");
    gen_fn gen_renderbuffers = (gen_fn) proc("glGenRenderbuffers");
    bind_fn bind_renderbuffer = (bind_fn) proc("glBindRenderbuffer");
    storage_fn storage = (storage_fn) proc("glRenderbufferStorage");
    attach_fn attach = (attach_fn) proc("glFramebufferRenderbuffer");
    status_fn status = (status_fn) proc("glCheckFramebufferStatus");
    GLuint fbo, rb[2];

    if (gen_framebuffers == NULL || bind_framebuffer == NULL || gen_renderbuffers == NULL
        || bind_renderbuffer == NULL || storage == NULL || attach == NULL || status == NULL) {
        return 0;
    }
    gen_framebuffers(1, &fbo);
    bind_framebuffer(GL_FRAMEBUFFER, fbo);
    gen_renderbuffers(2, rb);
    bind_renderbuffer(GL_RENDERBUFFER, rb[0]);
    storage(GL_RENDERBUFFER, GL_SRGB8_ALPHA8, width, height);
    attach(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb[0]);
    bind_renderbuffer(GL_RENDERBUFFER, rb[1]);
    storage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    attach(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb[1]);
    return status(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
}

int main(int argc, char **argv)
{
    FILE *in, *out;
    int width, height, smooth, srgb, prims, vertices, p, k, j, first = 0, current = -1;
    int *material, *mode, *count;
    double background[3], projection[16], modelview[16];
    double *positions, *normals, v[6];
    unsigned char *pixels;
    OSMesaContext ctx;

    if (argc != 3) {
        fprintf(stderr, "usage: %s GEOMETRY.txt OUT.rgba\n", argv[0]);
        return 2;
    }
    in = fopen(argv[1], "r");
    if (in == NULL) {
        return fail("cannot open the geometry file");
    }
    if (fscanf(in, "%d %d %d %d", &width, &height, &smooth, &srgb) != 4 || width <= 0
        || height <= 0
        || !read_doubles(in, background, 3) || !read_doubles(in, projection, 16)
        || !read_doubles(in, modelview, 16) || fscanf(in, "%d %d", &prims, &vertices) != 2
        || prims < 0 || vertices < 0) {
        return fail("malformed geometry header");
    }
    material = (int *) malloc(sizeof(int) * 3 * ((size_t) prims + 1));
    positions = (double *) malloc(sizeof(double) * 3 * ((size_t) vertices + 1));
    normals = (double *) malloc(sizeof(double) * 3 * ((size_t) vertices + 1));
    if (material == NULL || positions == NULL || normals == NULL) {
        return fail("out of memory");
    }
    mode = material + prims;
    count = mode + prims;
    for (p = 0; p < prims; p++) {
        if (fscanf(in, "%d %d %d", &material[p], &mode[p], &count[p]) != 3
            || count[p] < 0 || first + count[p] > vertices) {
            return fail("malformed primitive");
        }
        for (k = first; k < first + count[p]; k++) {
            if (!read_doubles(in, v, 6)) {
                return fail("malformed vertex");
            }
            for (j = 0; j < 3; j++) {
                positions[3 * k + j] = v[j];
                normals[3 * k + j] = v[3 + j];
            }
        }
        first += count[p];
    }
    fclose(in);
    ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, NULL);
    pixels = (unsigned char *) malloc((size_t) width * (size_t) height * 4);
    if (ctx == NULL || pixels == NULL
        || !OSMesaMakeCurrent(ctx, pixels, GL_UNSIGNED_BYTE, width, height)) {
        return fail("cannot create an OSMesa context");
    }
    if (srgb && !bind_srgb_framebuffer(width, height)) {
        return fail("cannot make an sRGB framebuffer object");
    }

    glViewport(0, 0, width, height);
    glClearColor((GLclampf) background[0], (GLclampf) background[1],
                 (GLclampf) background[2], 1.0f);
    glClearDepth(1.0);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glEnable(GL_NORMALIZE);
    glDisable(GL_CULL_FACE);
    glDisable(GL_DITHER);
    glDisable(GL_COLOR_MATERIAL);
    glDisable(GL_BLEND);
    glShadeModel(smooth ? GL_SMOOTH : GL_FLAT);
    glMatrixMode(GL_PROJECTION);
    glLoadMatrixd(projection);
    glMatrixMode(GL_MODELVIEW);
    glLoadMatrixd(modelview);
    calib_apply_lights();
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_NORMAL_ARRAY);
    glVertexPointer(3, GL_DOUBLE, 0, positions);
    glNormalPointer(GL_DOUBLE, 0, normals);
    for (p = 0, first = 0; p < prims; first += count[p], p++) {
        if (material[p] != current) {
            calib_apply_material(GL_FRONT_AND_BACK, (enum calib_material) material[p]);
            current = material[p];
        }
        glDrawArrays(mode[p] ? GL_POLYGON : GL_TRIANGLES, first, count[p]);
    }
    glFinish();
    if (srgb) {
        glDisable(GL_FRAMEBUFFER_SRGB);     /* read the stored (encoded) bytes as they are */
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, pixels);
    }

    out = fopen(argv[2], "wb");
    if (out == NULL
        || fwrite(pixels, 4, (size_t) width * (size_t) height, out)
           != (size_t) width * (size_t) height) {
        return fail("cannot write the image");
    }
    fclose(out);
    OSMesaDestroyContext(ctx);
    free(pixels);
    free(material);
    free(positions);
    free(normals);
    return 0;
}
