/*
 * CALIB_PRESETS_MEASURED_LINEAR_H: OpenGL 1.x lighting constants exported by calib 0.2.0
 * from the measured linear-light presets (model/presets_measured.toml) (view 0, sha256 6a447ad6bbc986e68fffa84eb0fe10045ef64b97aa5f67d9fbf791473a3edf1a) on 2026-12-18T02:05:58Z.
 *
 * calib_apply_material(face, CALIB_<NAME>) replaces the thesis' switch (seed, section
 * 3.3.3): it sets GL_AMBIENT, GL_DIFFUSE, GL_SPECULAR, GL_EMISSION and GL_SHININESS.
 * GL_FRONT_AND_BACK sets the front values on front faces and, for a material with a back
 * material (NAME_BACK_*), the back values on back faces; GL_FRONT or GL_BACK sets one
 * side (GL_BACK of a material without a back material gets its front values).
 *
 * calib_apply_lights() enables GL_LIGHTING, sets the light model and GL_LIGHT0..7
 * (enabled or disabled, every glLight parameter). Call it with the viewing matrix
 * (gluLookAt) as the current modelview: world-frame lights are transformed by it.
 * Eye-frame lights are set inside glPushMatrix/glLoadIdentity/glPopMatrix on the
 * modelview stack, which is left as it was, as is the matrix mode. The constants
 * assume glEnable(GL_NORMALIZE) and glShadeModel(GL_SMOOTH).
 *
 * Linear light (framebuffer_srgb): calib_apply_lights() enables GL_FRAMEBUFFER_SRGB, so
 * each fragment's color, and the clear color of a glClear after it, is taken as linear
 * and sRGB-encoded as it is written. That needs GL 3.0 or ARB_framebuffer_sRGB, and an
 * sRGB-capable color buffer: a default framebuffer asked for as such
 * (GLX_FRAMEBUFFER_SRGB_CAPABLE_ARB, WGL_FRAMEBUFFER_SRGB_CAPABLE_ARB, or
 * EGL_GL_COLORSPACE_KHR = EGL_GL_COLORSPACE_SRGB_KHR) or a framebuffer object with a
 * GL_SRGB8_ALPHA8 color attachment. Where the buffer is not sRGB-capable the enable
 * changes nothing, and the frames are darker than the fit: the constants were fitted
 * to encoded frames. Call it before glClear, so that the background is encoded too.
 *
 * C names: each run of characters of a material name that are not ASCII letters or
 * digits becomes one '_' (none at either end), then upper case; M_ is prefixed to a
 * name that starts with a digit or like an OpenGL macro (GL, GLU, GLX alone or before
 * '_'), and a name with no letter or digit becomes M.
 *   pbr_linear_masonry -> CALIB_PBR_LINEAR_MASONRY, PBR_LINEAR_MASONRY_*
 *   pbr_linear_concrete -> CALIB_PBR_LINEAR_CONCRETE, PBR_LINEAR_CONCRETE_*
 *   pbr_linear_aluminum_polished -> CALIB_PBR_LINEAR_ALUMINUM_POLISHED, PBR_LINEAR_ALUMINUM_POLISHED_*
 *   pbr_linear_aluminum_brushed -> CALIB_PBR_LINEAR_ALUMINUM_BRUSHED, PBR_LINEAR_ALUMINUM_BRUSHED_*
 *   pbr_linear_wood -> CALIB_PBR_LINEAR_WOOD, PBR_LINEAR_WOOD_*
 *   pbr_linear_steel -> CALIB_PBR_LINEAR_STEEL, PBR_LINEAR_STEEL_*
 */
#ifndef CALIB_PRESETS_MEASURED_LINEAR_H
#define CALIB_PRESETS_MEASURED_LINEAR_H

#include <GL/gl.h>

#ifndef GL_FRAMEBUFFER_SRGB
#define GL_FRAMEBUFFER_SRGB 0x8DB9
#endif

#ifdef __GNUC__
#define CALIB_MAYBE_UNUSED __attribute__((unused))
#else
#define CALIB_MAYBE_UNUSED
#endif

/* Materials (front, and back where a back material exists). */
static const GLfloat PBR_LINEAR_MASONRY_AMBIENT[4] = { 0.1036814f, 0.054320112f, 0.04412737f, 1.0f };
static const GLfloat PBR_LINEAR_MASONRY_DIFFUSE[4] = { 0.1036814f, 0.054320112f, 0.04412737f, 1.0f };
static const GLfloat PBR_LINEAR_MASONRY_SPECULAR[4] = { 0.32728314f, 0.07712264f, 0.02792832f, 1.0f };
static const GLfloat PBR_LINEAR_MASONRY_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_LINEAR_MASONRY_SHININESS = 5.878064f;
static const GLfloat PBR_LINEAR_CONCRETE_AMBIENT[4] = { 0.32345438f, 0.32345438f, 0.32345438f, 1.0f };
static const GLfloat PBR_LINEAR_CONCRETE_DIFFUSE[4] = { 0.32345438f, 0.32345438f, 0.32345438f, 1.0f };
static const GLfloat PBR_LINEAR_CONCRETE_SPECULAR[4] = { 0.72282743f, 0.72282743f, 0.72282743f, 1.0f };
static const GLfloat PBR_LINEAR_CONCRETE_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_LINEAR_CONCRETE_SHININESS = 12.711931f;
static const GLfloat PBR_LINEAR_ALUMINUM_POLISHED_AMBIENT[4] = { 0.15136681f, 0.14981835f, 0.15036306f, 1.0f };
static const GLfloat PBR_LINEAR_ALUMINUM_POLISHED_DIFFUSE[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_LINEAR_ALUMINUM_POLISHED_SPECULAR[4] = { 1.0f, 1.0f, 1.0f, 1.0f };
static const GLfloat PBR_LINEAR_ALUMINUM_POLISHED_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_LINEAR_ALUMINUM_POLISHED_SHININESS = 67.317696f;
static const GLfloat PBR_LINEAR_ALUMINUM_BRUSHED_AMBIENT[4] = { 0.23823623f, 0.23760445f, 0.2400274f, 1.0f };
static const GLfloat PBR_LINEAR_ALUMINUM_BRUSHED_DIFFUSE[4] = { 0.08394287f, 0.07922911f, 0.07672122f, 1.0f };
static const GLfloat PBR_LINEAR_ALUMINUM_BRUSHED_SPECULAR[4] = { 1.0f, 1.0f, 1.0f, 1.0f };
static const GLfloat PBR_LINEAR_ALUMINUM_BRUSHED_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_LINEAR_ALUMINUM_BRUSHED_SHININESS = 11.50175f;
static const GLfloat PBR_LINEAR_WOOD_AMBIENT[4] = { 0.35111585f, 0.22561596f, 0.12743945f, 1.0f };
static const GLfloat PBR_LINEAR_WOOD_DIFFUSE[4] = { 0.35111585f, 0.22561596f, 0.12743945f, 1.0f };
static const GLfloat PBR_LINEAR_WOOD_SPECULAR[4] = { 1.0f, 1.0f, 0.6230387f, 1.0f };
static const GLfloat PBR_LINEAR_WOOD_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_LINEAR_WOOD_SHININESS = 47.858646f;
static const GLfloat PBR_LINEAR_STEEL_AMBIENT[4] = { 0.22924154f, 0.22475196f, 0.21396239f, 1.0f };
static const GLfloat PBR_LINEAR_STEEL_DIFFUSE[4] = { 0.06694209f, 0.041009553f, 0.0f, 1.0f };
static const GLfloat PBR_LINEAR_STEEL_SPECULAR[4] = { 1.0f, 1.0f, 1.0f, 1.0f };
static const GLfloat PBR_LINEAR_STEEL_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_LINEAR_STEEL_SHININESS = 12.0800495f;

/* Light model and lights. */
static const GLfloat CALIB_LIGHT_MODEL_AMBIENT[4] = { 0.3f, 0.3f, 0.3f, 1.0f };
static const GLfloat CALIB_LIGHT0_AMBIENT[4] = { 0.5f, 0.5f, 0.5f, 1.0f };
static const GLfloat CALIB_LIGHT0_DIFFUSE[4] = { 0.8f, 0.8f, 0.8f, 1.0f };
static const GLfloat CALIB_LIGHT0_SPECULAR[4] = { 0.3f, 0.3f, 0.3f, 1.0f };
static const GLfloat CALIB_LIGHT0_POSITION[4] = { 0.0f, 0.0f, -0.14999998f, 1.0f };
static const GLfloat CALIB_LIGHT0_SPOT_DIRECTION[3] = { 0.0f, 0.0f, -1.0f };
static const GLfloat CALIB_LIGHT0_SPOT_EXPONENT = 0.0f;
static const GLfloat CALIB_LIGHT0_SPOT_CUTOFF = 180.0f;
static const GLfloat CALIB_LIGHT0_CONSTANT_ATTENUATION = 1.0f;
static const GLfloat CALIB_LIGHT0_LINEAR_ATTENUATION = 0.0f;
static const GLfloat CALIB_LIGHT0_QUADRATIC_ATTENUATION = 0.0f;
static const GLfloat CALIB_LIGHT1_AMBIENT[4] = { 0.5f, 0.5f, 0.5f, 1.0f };
static const GLfloat CALIB_LIGHT1_DIFFUSE[4] = { 0.8f, 0.8f, 0.8f, 1.0f };
static const GLfloat CALIB_LIGHT1_SPECULAR[4] = { 0.3f, 0.3f, 0.3f, 1.0f };
static const GLfloat CALIB_LIGHT1_POSITION[4] = { 0.0f, 0.0f, -1.85f, 1.0f };
static const GLfloat CALIB_LIGHT1_SPOT_DIRECTION[3] = { 0.0f, 0.0f, -1.0f };
static const GLfloat CALIB_LIGHT1_SPOT_EXPONENT = 0.0f;
static const GLfloat CALIB_LIGHT1_SPOT_CUTOFF = 180.0f;
static const GLfloat CALIB_LIGHT1_CONSTANT_ATTENUATION = 1.0f;
static const GLfloat CALIB_LIGHT1_LINEAR_ATTENUATION = 1.0f;
static const GLfloat CALIB_LIGHT1_QUADRATIC_ATTENUATION = 0.0f;
static const GLfloat CALIB_LIGHT2_AMBIENT[4] = { 0.5f, 0.5f, 0.5f, 1.0f };
static const GLfloat CALIB_LIGHT2_DIFFUSE[4] = { 0.8f, 0.8f, 0.8f, 1.0f };
static const GLfloat CALIB_LIGHT2_SPECULAR[4] = { 0.3f, 0.3f, 0.3f, 1.0f };
static const GLfloat CALIB_LIGHT2_POSITION[4] = { 0.0f, 0.0f, -0.14999998f, 1.0f };
static const GLfloat CALIB_LIGHT2_SPOT_DIRECTION[3] = { 0.0f, 0.0f, -1.0f };
static const GLfloat CALIB_LIGHT2_SPOT_EXPONENT = 0.0f;
static const GLfloat CALIB_LIGHT2_SPOT_CUTOFF = 180.0f;
static const GLfloat CALIB_LIGHT2_CONSTANT_ATTENUATION = 1.0f;
static const GLfloat CALIB_LIGHT2_LINEAR_ATTENUATION = 1.0f;
static const GLfloat CALIB_LIGHT2_QUADRATIC_ATTENUATION = 0.0f;
static const GLfloat CALIB_LIGHT3_AMBIENT[4] = { 0.5f, 0.5f, 0.5f, 1.0f };
static const GLfloat CALIB_LIGHT3_DIFFUSE[4] = { 0.8f, 0.8f, 0.8f, 1.0f };
static const GLfloat CALIB_LIGHT3_SPECULAR[4] = { 0.3f, 0.3f, 0.3f, 1.0f };
static const GLfloat CALIB_LIGHT3_POSITION[4] = { 0.0f, 0.0f, -0.14999998f, 1.0f };
static const GLfloat CALIB_LIGHT3_SPOT_DIRECTION[3] = { 0.0f, 0.0f, -1.0f };
static const GLfloat CALIB_LIGHT3_SPOT_EXPONENT = 0.0f;
static const GLfloat CALIB_LIGHT3_SPOT_CUTOFF = 180.0f;
static const GLfloat CALIB_LIGHT3_CONSTANT_ATTENUATION = 1.0f;
static const GLfloat CALIB_LIGHT3_LINEAR_ATTENUATION = 1.0f;
static const GLfloat CALIB_LIGHT3_QUADRATIC_ATTENUATION = 0.0f;
static const GLfloat CALIB_LIGHT4_AMBIENT[4] = { 0.5f, 0.5f, 0.5f, 1.0f };
static const GLfloat CALIB_LIGHT4_DIFFUSE[4] = { 0.8f, 0.8f, 0.8f, 1.0f };
static const GLfloat CALIB_LIGHT4_SPECULAR[4] = { 0.3f, 0.3f, 0.3f, 1.0f };
static const GLfloat CALIB_LIGHT4_POSITION[4] = { 0.0f, 0.0f, -1.85f, 1.0f };
static const GLfloat CALIB_LIGHT4_SPOT_DIRECTION[3] = { 0.0f, 0.0f, -1.0f };
static const GLfloat CALIB_LIGHT4_SPOT_EXPONENT = 0.0f;
static const GLfloat CALIB_LIGHT4_SPOT_CUTOFF = 180.0f;
static const GLfloat CALIB_LIGHT4_CONSTANT_ATTENUATION = 1.0f;
static const GLfloat CALIB_LIGHT4_LINEAR_ATTENUATION = 1.0f;
static const GLfloat CALIB_LIGHT4_QUADRATIC_ATTENUATION = 0.0f;

enum calib_material {
    CALIB_PBR_LINEAR_MASONRY,
    CALIB_PBR_LINEAR_CONCRETE,
    CALIB_PBR_LINEAR_ALUMINUM_POLISHED,
    CALIB_PBR_LINEAR_ALUMINUM_BRUSHED,
    CALIB_PBR_LINEAR_WOOD,
    CALIB_PBR_LINEAR_STEEL
};

static CALIB_MAYBE_UNUSED void calib_apply_material(GLenum face, enum calib_material m)
{
    switch (m) {
    case CALIB_PBR_LINEAR_MASONRY:
        glMaterialfv(face, GL_AMBIENT, PBR_LINEAR_MASONRY_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_LINEAR_MASONRY_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_LINEAR_MASONRY_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_LINEAR_MASONRY_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_LINEAR_MASONRY_SHININESS);
        break;
    case CALIB_PBR_LINEAR_CONCRETE:
        glMaterialfv(face, GL_AMBIENT, PBR_LINEAR_CONCRETE_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_LINEAR_CONCRETE_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_LINEAR_CONCRETE_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_LINEAR_CONCRETE_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_LINEAR_CONCRETE_SHININESS);
        break;
    case CALIB_PBR_LINEAR_ALUMINUM_POLISHED:
        glMaterialfv(face, GL_AMBIENT, PBR_LINEAR_ALUMINUM_POLISHED_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_LINEAR_ALUMINUM_POLISHED_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_LINEAR_ALUMINUM_POLISHED_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_LINEAR_ALUMINUM_POLISHED_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_LINEAR_ALUMINUM_POLISHED_SHININESS);
        break;
    case CALIB_PBR_LINEAR_ALUMINUM_BRUSHED:
        glMaterialfv(face, GL_AMBIENT, PBR_LINEAR_ALUMINUM_BRUSHED_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_LINEAR_ALUMINUM_BRUSHED_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_LINEAR_ALUMINUM_BRUSHED_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_LINEAR_ALUMINUM_BRUSHED_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_LINEAR_ALUMINUM_BRUSHED_SHININESS);
        break;
    case CALIB_PBR_LINEAR_WOOD:
        glMaterialfv(face, GL_AMBIENT, PBR_LINEAR_WOOD_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_LINEAR_WOOD_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_LINEAR_WOOD_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_LINEAR_WOOD_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_LINEAR_WOOD_SHININESS);
        break;
    case CALIB_PBR_LINEAR_STEEL:
        glMaterialfv(face, GL_AMBIENT, PBR_LINEAR_STEEL_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_LINEAR_STEEL_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_LINEAR_STEEL_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_LINEAR_STEEL_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_LINEAR_STEEL_SHININESS);
        break;
    }
}

static CALIB_MAYBE_UNUSED void calib_apply_lights(void)
{
    glEnable(GL_LIGHTING);
    /* Linear light: fragments are sRGB-encoded as they are written (see the top). */
    glEnable(GL_FRAMEBUFFER_SRGB);
    glLightModelfv(GL_LIGHT_MODEL_AMBIENT, CALIB_LIGHT_MODEL_AMBIENT);
    glLightModeli(GL_LIGHT_MODEL_LOCAL_VIEWER, GL_TRUE);
    glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, GL_TRUE);
    /* GL_LIGHT0: rig, world frame */
    glEnable(GL_LIGHT0);
    glLightfv(GL_LIGHT0, GL_AMBIENT, CALIB_LIGHT0_AMBIENT);
    glLightfv(GL_LIGHT0, GL_DIFFUSE, CALIB_LIGHT0_DIFFUSE);
    glLightfv(GL_LIGHT0, GL_SPECULAR, CALIB_LIGHT0_SPECULAR);
    glLightf(GL_LIGHT0, GL_SPOT_EXPONENT, CALIB_LIGHT0_SPOT_EXPONENT);
    glLightf(GL_LIGHT0, GL_SPOT_CUTOFF, CALIB_LIGHT0_SPOT_CUTOFF);
    glLightf(GL_LIGHT0, GL_CONSTANT_ATTENUATION, CALIB_LIGHT0_CONSTANT_ATTENUATION);
    glLightf(GL_LIGHT0, GL_LINEAR_ATTENUATION, CALIB_LIGHT0_LINEAR_ATTENUATION);
    glLightf(GL_LIGHT0, GL_QUADRATIC_ATTENUATION, CALIB_LIGHT0_QUADRATIC_ATTENUATION);
    glLightfv(GL_LIGHT0, GL_POSITION, CALIB_LIGHT0_POSITION);
    glLightfv(GL_LIGHT0, GL_SPOT_DIRECTION, CALIB_LIGHT0_SPOT_DIRECTION);
    /* GL_LIGHT1: rig, world frame */
    glEnable(GL_LIGHT1);
    glLightfv(GL_LIGHT1, GL_AMBIENT, CALIB_LIGHT1_AMBIENT);
    glLightfv(GL_LIGHT1, GL_DIFFUSE, CALIB_LIGHT1_DIFFUSE);
    glLightfv(GL_LIGHT1, GL_SPECULAR, CALIB_LIGHT1_SPECULAR);
    glLightf(GL_LIGHT1, GL_SPOT_EXPONENT, CALIB_LIGHT1_SPOT_EXPONENT);
    glLightf(GL_LIGHT1, GL_SPOT_CUTOFF, CALIB_LIGHT1_SPOT_CUTOFF);
    glLightf(GL_LIGHT1, GL_CONSTANT_ATTENUATION, CALIB_LIGHT1_CONSTANT_ATTENUATION);
    glLightf(GL_LIGHT1, GL_LINEAR_ATTENUATION, CALIB_LIGHT1_LINEAR_ATTENUATION);
    glLightf(GL_LIGHT1, GL_QUADRATIC_ATTENUATION, CALIB_LIGHT1_QUADRATIC_ATTENUATION);
    glLightfv(GL_LIGHT1, GL_POSITION, CALIB_LIGHT1_POSITION);
    glLightfv(GL_LIGHT1, GL_SPOT_DIRECTION, CALIB_LIGHT1_SPOT_DIRECTION);
    /* GL_LIGHT2: rig, world frame */
    glEnable(GL_LIGHT2);
    glLightfv(GL_LIGHT2, GL_AMBIENT, CALIB_LIGHT2_AMBIENT);
    glLightfv(GL_LIGHT2, GL_DIFFUSE, CALIB_LIGHT2_DIFFUSE);
    glLightfv(GL_LIGHT2, GL_SPECULAR, CALIB_LIGHT2_SPECULAR);
    glLightf(GL_LIGHT2, GL_SPOT_EXPONENT, CALIB_LIGHT2_SPOT_EXPONENT);
    glLightf(GL_LIGHT2, GL_SPOT_CUTOFF, CALIB_LIGHT2_SPOT_CUTOFF);
    glLightf(GL_LIGHT2, GL_CONSTANT_ATTENUATION, CALIB_LIGHT2_CONSTANT_ATTENUATION);
    glLightf(GL_LIGHT2, GL_LINEAR_ATTENUATION, CALIB_LIGHT2_LINEAR_ATTENUATION);
    glLightf(GL_LIGHT2, GL_QUADRATIC_ATTENUATION, CALIB_LIGHT2_QUADRATIC_ATTENUATION);
    glLightfv(GL_LIGHT2, GL_POSITION, CALIB_LIGHT2_POSITION);
    glLightfv(GL_LIGHT2, GL_SPOT_DIRECTION, CALIB_LIGHT2_SPOT_DIRECTION);
    /* GL_LIGHT3: rig, world frame */
    glEnable(GL_LIGHT3);
    glLightfv(GL_LIGHT3, GL_AMBIENT, CALIB_LIGHT3_AMBIENT);
    glLightfv(GL_LIGHT3, GL_DIFFUSE, CALIB_LIGHT3_DIFFUSE);
    glLightfv(GL_LIGHT3, GL_SPECULAR, CALIB_LIGHT3_SPECULAR);
    glLightf(GL_LIGHT3, GL_SPOT_EXPONENT, CALIB_LIGHT3_SPOT_EXPONENT);
    glLightf(GL_LIGHT3, GL_SPOT_CUTOFF, CALIB_LIGHT3_SPOT_CUTOFF);
    glLightf(GL_LIGHT3, GL_CONSTANT_ATTENUATION, CALIB_LIGHT3_CONSTANT_ATTENUATION);
    glLightf(GL_LIGHT3, GL_LINEAR_ATTENUATION, CALIB_LIGHT3_LINEAR_ATTENUATION);
    glLightf(GL_LIGHT3, GL_QUADRATIC_ATTENUATION, CALIB_LIGHT3_QUADRATIC_ATTENUATION);
    glLightfv(GL_LIGHT3, GL_POSITION, CALIB_LIGHT3_POSITION);
    glLightfv(GL_LIGHT3, GL_SPOT_DIRECTION, CALIB_LIGHT3_SPOT_DIRECTION);
    /* GL_LIGHT4: rig, world frame */
    glEnable(GL_LIGHT4);
    glLightfv(GL_LIGHT4, GL_AMBIENT, CALIB_LIGHT4_AMBIENT);
    glLightfv(GL_LIGHT4, GL_DIFFUSE, CALIB_LIGHT4_DIFFUSE);
    glLightfv(GL_LIGHT4, GL_SPECULAR, CALIB_LIGHT4_SPECULAR);
    glLightf(GL_LIGHT4, GL_SPOT_EXPONENT, CALIB_LIGHT4_SPOT_EXPONENT);
    glLightf(GL_LIGHT4, GL_SPOT_CUTOFF, CALIB_LIGHT4_SPOT_CUTOFF);
    glLightf(GL_LIGHT4, GL_CONSTANT_ATTENUATION, CALIB_LIGHT4_CONSTANT_ATTENUATION);
    glLightf(GL_LIGHT4, GL_LINEAR_ATTENUATION, CALIB_LIGHT4_LINEAR_ATTENUATION);
    glLightf(GL_LIGHT4, GL_QUADRATIC_ATTENUATION, CALIB_LIGHT4_QUADRATIC_ATTENUATION);
    glLightfv(GL_LIGHT4, GL_POSITION, CALIB_LIGHT4_POSITION);
    glLightfv(GL_LIGHT4, GL_SPOT_DIRECTION, CALIB_LIGHT4_SPOT_DIRECTION);
    glDisable(GL_LIGHT5);
    glDisable(GL_LIGHT6);
    glDisable(GL_LIGHT7);
}

#endif /* CALIB_PRESETS_MEASURED_LINEAR_H */
