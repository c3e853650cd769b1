/*
 * CALIB_PRESETS_MEASURED_H: OpenGL 1.x lighting constants exported by calib 0.2.0
 * from the measured presets (model/presets_measured.toml) (view 0, sha256 fa6f462e551f162cbd81a9dd8c8366c4a8c2902349a0f13f428c01de6ab0e211) on 2026-12-18T02:05:58Z.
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
 * C names: each run of characters of a material name that are not ASCII letters or
 * digits becomes one '_' (none at either end), then upper case; M_ is prefixed to a
 * name that starts with a digit or like an OpenGL macro (GL, GLU, GLX alone or before
 * '_'), and a name with no letter or digit becomes M.
 *   pbr_masonry -> CALIB_PBR_MASONRY, PBR_MASONRY_*
 *   pbr_concrete -> CALIB_PBR_CONCRETE, PBR_CONCRETE_*
 *   pbr_aluminum_polished -> CALIB_PBR_ALUMINUM_POLISHED, PBR_ALUMINUM_POLISHED_*
 *   pbr_aluminum_brushed -> CALIB_PBR_ALUMINUM_BRUSHED, PBR_ALUMINUM_BRUSHED_*
 *   pbr_wood -> CALIB_PBR_WOOD, PBR_WOOD_*
 *   pbr_steel -> CALIB_PBR_STEEL, PBR_STEEL_*
 */
#ifndef CALIB_PRESETS_MEASURED_H
#define CALIB_PRESETS_MEASURED_H

#include <GL/gl.h>

#ifdef __GNUC__
#define CALIB_MAYBE_UNUSED __attribute__((unused))
#else
#define CALIB_MAYBE_UNUSED
#endif

/* Materials (front, and back where a back material exists). */
static const GLfloat PBR_MASONRY_AMBIENT[4] = { 0.33963776f, 0.28787625f, 0.27717885f, 1.0f };
static const GLfloat PBR_MASONRY_DIFFUSE[4] = { 0.18678153f, 0.051561967f, 0.0087602185f, 1.0f };
static const GLfloat PBR_MASONRY_SPECULAR[4] = { 0.18928573f, 0.1890432f, 0.18739793f, 1.0f };
static const GLfloat PBR_MASONRY_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_MASONRY_SHININESS = 5.53995f;
static const GLfloat PBR_CONCRETE_AMBIENT[4] = { 0.6452092f, 0.6452092f, 0.6452092f, 1.0f };
static const GLfloat PBR_CONCRETE_DIFFUSE[4] = { 0.14957036f, 0.14957036f, 0.14957036f, 1.0f };
static const GLfloat PBR_CONCRETE_SPECULAR[4] = { 0.36998236f, 0.36998236f, 0.36998236f, 1.0f };
static const GLfloat PBR_CONCRETE_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_CONCRETE_SHININESS = 7.8874125f;
static const GLfloat PBR_ALUMINUM_POLISHED_AMBIENT[4] = { 0.42454827f, 0.42255268f, 0.42324343f, 1.0f };
static const GLfloat PBR_ALUMINUM_POLISHED_DIFFUSE[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_ALUMINUM_POLISHED_SPECULAR[4] = { 1.0f, 1.0f, 1.0f, 1.0f };
static const GLfloat PBR_ALUMINUM_POLISHED_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_ALUMINUM_POLISHED_SHININESS = 63.862263f;
static const GLfloat PBR_ALUMINUM_BRUSHED_AMBIENT[4] = { 0.5478322f, 0.54690707f, 0.54977447f, 1.0f };
static const GLfloat PBR_ALUMINUM_BRUSHED_DIFFUSE[4] = { 0.030291086f, 0.027230013f, 0.023960697f, 1.0f };
static const GLfloat PBR_ALUMINUM_BRUSHED_SPECULAR[4] = { 1.0f, 1.0f, 1.0f, 1.0f };
static const GLfloat PBR_ALUMINUM_BRUSHED_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_ALUMINUM_BRUSHED_SHININESS = 14.035679f;
static const GLfloat PBR_WOOD_AMBIENT[4] = { 0.67696047f, 0.61849606f, 0.48616123f, 1.0f };
static const GLfloat PBR_WOOD_DIFFUSE[4] = { 0.1437237f, 0.014694377f, 0.0f, 1.0f };
static const GLfloat PBR_WOOD_SPECULAR[4] = { 0.58895373f, 0.7386035f, 0.5296742f, 1.0f };
static const GLfloat PBR_WOOD_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_WOOD_SHININESS = 23.68502f;
static const GLfloat PBR_STEEL_AMBIENT[4] = { 0.53458923f, 0.5250753f, 0.49939573f, 1.0f };
static const GLfloat PBR_STEEL_DIFFUSE[4] = { 0.025517907f, 0.012493626f, 0.0f, 1.0f };
static const GLfloat PBR_STEEL_SPECULAR[4] = { 1.0f, 1.0f, 1.0f, 1.0f };
static const GLfloat PBR_STEEL_EMISSION[4] = { 0.0f, 0.0f, 0.0f, 1.0f };
static const GLfloat PBR_STEEL_SHININESS = 14.435997f;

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
    CALIB_PBR_MASONRY,
    CALIB_PBR_CONCRETE,
    CALIB_PBR_ALUMINUM_POLISHED,
    CALIB_PBR_ALUMINUM_BRUSHED,
    CALIB_PBR_WOOD,
    CALIB_PBR_STEEL
};

static CALIB_MAYBE_UNUSED void calib_apply_material(GLenum face, enum calib_material m)
{
    switch (m) {
    case CALIB_PBR_MASONRY:
        glMaterialfv(face, GL_AMBIENT, PBR_MASONRY_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_MASONRY_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_MASONRY_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_MASONRY_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_MASONRY_SHININESS);
        break;
    case CALIB_PBR_CONCRETE:
        glMaterialfv(face, GL_AMBIENT, PBR_CONCRETE_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_CONCRETE_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_CONCRETE_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_CONCRETE_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_CONCRETE_SHININESS);
        break;
    case CALIB_PBR_ALUMINUM_POLISHED:
        glMaterialfv(face, GL_AMBIENT, PBR_ALUMINUM_POLISHED_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_ALUMINUM_POLISHED_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_ALUMINUM_POLISHED_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_ALUMINUM_POLISHED_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_ALUMINUM_POLISHED_SHININESS);
        break;
    case CALIB_PBR_ALUMINUM_BRUSHED:
        glMaterialfv(face, GL_AMBIENT, PBR_ALUMINUM_BRUSHED_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_ALUMINUM_BRUSHED_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_ALUMINUM_BRUSHED_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_ALUMINUM_BRUSHED_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_ALUMINUM_BRUSHED_SHININESS);
        break;
    case CALIB_PBR_WOOD:
        glMaterialfv(face, GL_AMBIENT, PBR_WOOD_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_WOOD_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_WOOD_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_WOOD_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_WOOD_SHININESS);
        break;
    case CALIB_PBR_STEEL:
        glMaterialfv(face, GL_AMBIENT, PBR_STEEL_AMBIENT);
        glMaterialfv(face, GL_DIFFUSE, PBR_STEEL_DIFFUSE);
        glMaterialfv(face, GL_SPECULAR, PBR_STEEL_SPECULAR);
        glMaterialfv(face, GL_EMISSION, PBR_STEEL_EMISSION);
        glMaterialf(face, GL_SHININESS, PBR_STEEL_SHININESS);
        break;
    }
}

static CALIB_MAYBE_UNUSED void calib_apply_lights(void)
{
    glEnable(GL_LIGHTING);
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

#endif /* CALIB_PRESETS_MEASURED_H */
