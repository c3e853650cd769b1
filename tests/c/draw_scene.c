/*
 * draw_scene.c: draws a scene through OSMesa with nothing but the constants of a header that
 * `calib export --format c` wrote (tests/test_export.py). C89, and valid C++.
 *
 * usage: draw_scene GEOMETRY.txt OUT.rgba    (compile with -I<folder of lighting.h>)
 *
 * GEOMETRY.txt, whitespace-separated, as the test writes it:
 *   width height smooth(1|0)
 *   background r g b
 *   projection (16 numbers, column-major, for glLoadMatrixd)
 *   modelview  (16 numbers: the viewing matrix, gluLookAt's)
 *   P N                             number of primitives, of vertices in all
 *   P times: material mode count    material: enum calib_material value; mode 0 GL_TRIANGLES,
 *            count x (px py pz nx ny nz)                                   1 GL_POLYGON
 * OUT.rgba: width x height RGBA bytes, bottom row first (as OSMesa stores them).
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

int main(int argc, char **argv)
{
    FILE *in, *out;
    int width, height, smooth, prims, vertices, p, k, j, first = 0, current = -1;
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
    if (fscanf(in, "%d %d %d", &width, &height, &smooth) != 3 || width <= 0 || height <= 0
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
