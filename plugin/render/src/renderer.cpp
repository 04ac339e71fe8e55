// The off-screen renderer: EGL (surfaceless), an OpenGL 3.3 core framebuffer, rods and Bullet
// shapes as shaded triangles, a ground grid, read back as RGB.
#define GL_GLEXT_PROTOTYPES
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>
#include <GL/glext.h>

#include <BulletCollision/CollisionShapes/btShapeHull.h>

#include <atomic>
#include <cmath>
#include <map>
#include <sstream>

#include "cgarods/render/renderer.h"
#include "cgarods/bullet/cosserat_body.h"
#include "cgarods/bullet/rod_body.h"
#include "cosserat_tube.h"

namespace cgarods {
inline namespace CGAROD_ABI_NAMESPACE {

namespace {

std::atomic<int> g_contexts{0};

std::string eglFailure(const char* call) {
    std::ostringstream msg;
    msg << "EGL: " << call << " failed (error 0x" << std::hex << eglGetError() << ")";
    return msg.str();
}

const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec3 colour;
uniform mat4 viewProjection;
uniform vec3 uniformColour;
uniform int vertexColour;
out vec3 vNormal;
out vec3 vColour;
out vec3 vPosition;
void main() {
    gl_Position = viewProjection * vec4(position, 1.0);
    vNormal = normal;
    vColour = vertexColour != 0 ? colour : uniformColour;
    vPosition = position;
}
)";

const char* kFragmentShader = R"(#version 330 core
in vec3 vNormal;
in vec3 vColour;
in vec3 vPosition;
uniform vec3 eye;
uniform int lit;
out vec4 fragColour;
void main() {
    if (lit == 0) { fragColour = vec4(vColour, 1.0); return; }
    vec3 n = normalize(vNormal);
    float head = abs(dot(n, normalize(eye - vPosition)));
    float key = max(dot(n * sign(dot(n, eye - vPosition)), normalize(vec3(0.3, -0.5, 1.0))), 0.0);
    fragColour = vec4(vColour * (0.3 + 0.4 * head + 0.35 * key), 1.0);
}
)";

GLuint compile(GLenum type, const char* source) {
    const GLuint s = glCreateShader(type);
    glShaderSource(s, 1, &source, nullptr);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[1024];
        glGetShaderInfoLog(s, sizeof log, nullptr, log);
        throw RenderError(std::string("OpenGL: a shader did not compile: ") + log);
    }
    return s;
}

std::array<double, 16> multiply(const std::array<double, 16>& a, const std::array<double, 16>& b) {  // column-major
    std::array<double, 16> c{};
    for (int col = 0; col < 4; ++col)
        for (int row = 0; row < 4; ++row) {
            double s = 0;
            for (int k = 0; k < 4; ++k) s += a[static_cast<size_t>(k * 4 + row)] * b[static_cast<size_t>(col * 4 + k)];
            c[static_cast<size_t>(col * 4 + row)] = s;
        }
    return c;
}

// The camera's view-projection matrix (column-major), for an aspect ratio.
std::array<double, 16> viewProjection(const CameraView& c, double aspect) {
    cga::Vec3 f = c.target - c.position;
    f = (1.0 / cga::norm(f)) * f;
    cga::Vec3 s = cga::cross(f, c.up);
    if (!(cga::norm(s) > 1e-9)) s = cga::cross(f, cga::Vec3{0, 1, 0});
    s = (1.0 / cga::norm(s)) * s;
    const cga::Vec3 u = cga::cross(s, f);
    std::array<double, 16> view{s.x, u.x, -f.x, 0, s.y, u.y, -f.y, 0, s.z, u.z, -f.z, 0,
                                -cga::dot(s, c.position), -cga::dot(u, c.position), cga::dot(f, c.position), 1};
    const double n = 0.01, far = 200, t = 1.0 / std::tan(0.5 * c.fovDegrees * M_PI / 180);
    std::array<double, 16> projection{t / aspect, 0, 0, 0, 0, t, 0, 0, 0, 0, (far + n) / (n - far), -1, 0, 0, 2 * far * n / (n - far), 0};
    return multiply(projection, view);
}

void push(std::vector<float>& out, const cga::Vec3& p, const cga::Vec3& n, const std::array<float, 3>& c) {
    out.insert(out.end(), {float(p.x), float(p.y), float(p.z), float(n.x), float(n.y), float(n.z), c[0], c[1], c[2]});
}

cga::Vec3 v3(const btVector3& v) { return {double(v.x()), double(v.y()), double(v.z())}; }

// A concave shape's triangles in its own frame.
struct Collect : btTriangleCallback {
    std::vector<btVector3> triangles;
    void processTriangle(btVector3* t, int, int) override { triangles.insert(triangles.end(), {t[0], t[1], t[2]}); }
};

}  // namespace

struct OffscreenRenderer::Gl {
    EGLDisplay display = EGL_NO_DISPLAY;
    EGLContext context = EGL_NO_CONTEXT;
    GLuint fbo = 0, colour = 0, depth = 0, program = 0, vao = 0, vbo = 0;
    GLint uViewProjection = -1, uColour = -1, uVertexColour = -1, uEye = -1, uLit = -1;
    std::map<const btCollisionShape*, std::vector<btVector3>> shapeTriangles;  // local frame, cached
};

bool CameraView::project(const cga::Vec3& x, int width, int height, double& px, double& py) const {
    const std::array<double, 16> m = viewProjection(*this, double(width) / height);
    const double X = m[0] * x.x + m[4] * x.y + m[8] * x.z + m[12], Y = m[1] * x.x + m[5] * x.y + m[9] * x.z + m[13];
    const double W = m[3] * x.x + m[7] * x.y + m[11] * x.z + m[15];
    if (!(W > 1e-9)) return false;
    px = (X / W + 1) * 0.5 * width;
    py = (1 - Y / W) * 0.5 * height;
    return true;
}

int OffscreenRenderer::contextsCreated() { return g_contexts.load(); }

OffscreenRenderer::OffscreenRenderer(int width, int height) : m_width(width), m_height(height), m_gl(std::make_unique<Gl>()) {
    if (width < 16 || height < 16 || width > 8192 || height > 8192)
        throw std::invalid_argument("OffscreenRenderer: width and height must be in [16, 8192]");
    auto getDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (!getDisplay) throw RenderError("EGL: no eglGetPlatformDisplayEXT (is libEGL with Mesa installed?)");
    Gl& g = *m_gl;
    g.display = getDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (g.display == EGL_NO_DISPLAY) throw RenderError(eglFailure("eglGetPlatformDisplayEXT(surfaceless)"));
    EGLint major = 0, minor = 0;
    if (!eglInitialize(g.display, &major, &minor)) throw RenderError(eglFailure("eglInitialize"));
    const EGLint attributes[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint configs = 0;
    eglChooseConfig(g.display, attributes, &config, 1, &configs);
    if (!eglBindAPI(EGL_OPENGL_API)) throw RenderError(eglFailure("eglBindAPI(OpenGL)"));
    const EGLint context[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3, EGL_CONTEXT_OPENGL_PROFILE_MASK,
                              EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    g.context = eglCreateContext(g.display, configs > 0 ? config : nullptr, EGL_NO_CONTEXT, context);
    if (g.context == EGL_NO_CONTEXT) throw RenderError(eglFailure("eglCreateContext(OpenGL 3.3 core)"));
    ++g_contexts;
    if (!eglMakeCurrent(g.display, EGL_NO_SURFACE, EGL_NO_SURFACE, g.context)) throw RenderError(eglFailure("eglMakeCurrent"));
    m_rendererName = reinterpret_cast<const char*>(glGetString(GL_RENDERER));

    glGenFramebuffers(1, &g.fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, g.fbo);
    glGenRenderbuffers(1, &g.colour);
    glBindRenderbuffer(GL_RENDERBUFFER, g.colour);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, g.colour);
    glGenRenderbuffers(1, &g.depth);
    glBindRenderbuffer(GL_RENDERBUFFER, g.depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, g.depth);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) throw RenderError("OpenGL: the framebuffer is not complete");

    g.program = glCreateProgram();
    glAttachShader(g.program, compile(GL_VERTEX_SHADER, kVertexShader));
    glAttachShader(g.program, compile(GL_FRAGMENT_SHADER, kFragmentShader));
    glLinkProgram(g.program);
    GLint linked = 0;
    glGetProgramiv(g.program, GL_LINK_STATUS, &linked);
    if (!linked) throw RenderError("OpenGL: the shaders did not link");
    g.uViewProjection = glGetUniformLocation(g.program, "viewProjection");
    g.uColour = glGetUniformLocation(g.program, "uniformColour");
    g.uVertexColour = glGetUniformLocation(g.program, "vertexColour");
    g.uEye = glGetUniformLocation(g.program, "eye");
    g.uLit = glGetUniformLocation(g.program, "lit");
    glGenVertexArrays(1, &g.vao);
    glBindVertexArray(g.vao);
    glGenBuffers(1, &g.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
    for (GLuint a = 0; a < 3; ++a) {
        glEnableVertexAttribArray(a);
        glVertexAttribPointer(a, 3, GL_FLOAT, GL_FALSE, 9 * sizeof(float), reinterpret_cast<void*>(size_t(3 * a) * sizeof(float)));
    }
    m_pixels.resize(static_cast<size_t>(4 * width * height));
    m_rgb.resize(static_cast<size_t>(3 * width * height));
}

OffscreenRenderer::~OffscreenRenderer() {
    Gl& g = *m_gl;
    if (g.context != EGL_NO_CONTEXT) {
        glDeleteBuffers(1, &g.vbo);
        glDeleteVertexArrays(1, &g.vao);
        glDeleteProgram(g.program);
        glDeleteRenderbuffers(1, &g.colour);
        glDeleteRenderbuffers(1, &g.depth);
        glDeleteFramebuffers(1, &g.fbo);
        eglMakeCurrent(g.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        eglDestroyContext(g.display, g.context);
    }
    if (g.display != EGL_NO_DISPLAY) eglTerminate(g.display);
}

void OffscreenRenderer::begin(const CameraView& camera) {
    Gl& g = *m_gl;
    eglMakeCurrent(g.display, EGL_NO_SURFACE, EGL_NO_SURFACE, g.context);
    m_camera = camera;
    const std::array<double, 16> m = viewProjection(camera, double(m_width) / m_height);
    for (size_t k = 0; k < 16; ++k) m_viewProjection[k] = float(m[k]);
    glBindFramebuffer(GL_FRAMEBUFFER, g.fbo);
    glViewport(0, 0, m_width, m_height);
    glEnable(GL_DEPTH_TEST);
    glClearColor(m_background[0], m_background[1], m_background[2], 1);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glUseProgram(g.program);
    glUniformMatrix4fv(g.uViewProjection, 1, GL_FALSE, m_viewProjection.data());
    glUniform3f(g.uEye, float(camera.position.x), float(camera.position.y), float(camera.position.z));
    glBindVertexArray(g.vao);
    glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
    if (m_grid) {  // 0.25 m squares over 10 x 10 m at z = 0, unlit
        std::vector<float> lines;
        const std::array<float, 3> c{0.72f, 0.74f, 0.78f};
        for (int k = -20; k <= 20; ++k) {
            const double a = 0.25 * k;
            push(lines, {a, -5, 0}, {0, 0, 1}, c), push(lines, {a, 5, 0}, {0, 0, 1}, c);
            push(lines, {-5, a, 0}, {0, 0, 1}, c), push(lines, {5, a, 0}, {0, 0, 1}, c);
        }
        glUniform1i(g.uLit, 0);
        glUniform1i(g.uVertexColour, 1);
        glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(lines.size() * sizeof(float)), lines.data(), GL_STREAM_DRAW);
        glDrawArrays(GL_LINES, 0, GLsizei(lines.size() / 9));
    }
}

void OffscreenRenderer::drawMesh(const std::vector<float>& interleaved, const std::array<float, 3>& rgb, bool perVertexColour) {
    if (interleaved.empty()) return;
    Gl& g = *m_gl;
    glUniform1i(g.uLit, 1);
    glUniform1i(g.uVertexColour, perVertexColour ? 1 : 0);
    glUniform3f(g.uColour, rgb[0], rgb[1], rgb[2]);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(interleaved.size() * sizeof(float)), interleaved.data(), GL_STREAM_DRAW);
    glDrawArrays(GL_TRIANGLES, 0, GLsizei(interleaved.size() / 9));
}

void OffscreenRenderer::drawTriangles(const std::vector<cga::Vec3>& vertices, const std::array<float, 3>& rgb) {
    std::vector<float> out;
    out.reserve(vertices.size() * 9);
    for (size_t k = 0; k + 2 < vertices.size(); k += 3) {
        cga::Vec3 n = cga::cross(vertices[k + 1] - vertices[k], vertices[k + 2] - vertices[k]);
        const double len = cga::norm(n);
        n = len > 0 ? (1.0 / len) * n : cga::Vec3{0, 0, 1};
        for (size_t j = 0; j < 3; ++j) push(out, vertices[k + j], n, rgb);
    }
    drawMesh(out, rgb, false);
}

void OffscreenRenderer::drawShape(const btCollisionShape* shape, const btTransform& T, const std::array<float, 3>& rgb) {
    Gl& g = *m_gl;
    std::vector<cga::Vec3> world;
    if (shape->getShapeType() == STATIC_PLANE_PROXYTYPE) {
        // A 20 m square of the plane around where the camera looks.
        const auto* plane = static_cast<const btStaticPlaneShape*>(shape);
        const cga::Vec3 n = v3(T.getBasis() * plane->getPlaneNormal());
        const double d = double(plane->getPlaneConstant()) + cga::dot(n, v3(T.getOrigin()));
        const cga::Vec3 c = m_camera.target - (cga::dot(n, m_camera.target) - d) * n;
        cga::Vec3 u = cga::cross(n, std::abs(n.z) < 0.9 ? cga::Vec3{0, 0, 1} : cga::Vec3{1, 0, 0});
        u = (10.0 / cga::norm(u)) * u;
        const cga::Vec3 v = cga::cross(n, u);
        // Just below the grid, so that the grid shows on a ground plane at z = 0.
        const cga::Vec3 o = c - 1e-3 * n;
        world = {o - u - v, o + u - v, o + u + v, o - u - v, o + u + v, o - u + v};
        drawTriangles(world, rgb);
        return;
    }
    if (shape->isCompound()) {
        const auto* compound = static_cast<const btCompoundShape*>(shape);
        for (int k = 0; k < compound->getNumChildShapes(); ++k)
            drawShape(compound->getChildShape(k), T * compound->getChildTransform(k), rgb);
        return;
    }
    auto cached = g.shapeTriangles.find(shape);
    if (cached == g.shapeTriangles.end()) {
        std::vector<btVector3> local;
        if (shape->isConvex()) {
            btShapeHull hull(static_cast<const btConvexShape*>(shape));
            hull.buildHull(shape->getMargin(), 1);
            const btVector3* p = hull.getVertexPointer();
            const unsigned* index = hull.getIndexPointer();
            for (int k = 0; k < hull.numIndices(); ++k) local.push_back(p[index[k]]);
        } else if (shape->isConcave()) {
            Collect collect;
            static_cast<const btConcaveShape*>(shape)->processAllTriangles(&collect, btVector3(-1e4, -1e4, -1e4),
                                                                          btVector3(1e4, 1e4, 1e4));
            local = std::move(collect.triangles);
        }
        cached = g.shapeTriangles.emplace(shape, std::move(local)).first;
    }
    world.reserve(cached->second.size());
    for (const btVector3& p : cached->second) world.push_back(v3(T * p));
    drawTriangles(world, rgb);
}

void OffscreenRenderer::drawWorld(const btCollisionWorld& world) {
    const btCollisionObjectArray& objects = world.getCollisionObjectArray();
    for (int k = 0; k < objects.size(); ++k) {
        const btCollisionObject* object = objects[k];
        if (const RodBody* rod = RodBody::upcast(object)) {
            // The rod's surface, smooth shaded (normals averaged at the nodes), coloured by the
            // stretch of its surface triangles' edges when asked.
            const Rod& r = rod->rod();
            const auto& triangles = rod->sphereTree().triangles();
            std::vector<cga::Vec3> normals(static_cast<size_t>(r.nodeCount()), cga::Vec3{0, 0, 0});
            std::vector<double> strain(static_cast<size_t>(r.nodeCount()), 0.0);
            for (const SurfaceTriangle& t : triangles) {
                const cga::Vec3 n = cga::cross(r.position(t[1]) - r.position(t[0]), r.position(t[2]) - r.position(t[0]));
                for (int i : t) normals[static_cast<size_t>(i)] = normals[static_cast<size_t>(i)] + n;
                if (m_strain)
                    for (size_t e = 0; e < 3; ++e) {
                        const int a = t[e], b = t[(e + 1) % 3];
                        const double l = cga::norm(r.position(a) - r.position(b)), l0 = cga::norm(r.restPosition(a) - r.restPosition(b));
                        const double s = l0 > 0 ? std::abs(l / l0 - 1) : 0;
                        strain[static_cast<size_t>(a)] = std::max(strain[static_cast<size_t>(a)], s);
                        strain[static_cast<size_t>(b)] = std::max(strain[static_cast<size_t>(b)], s);
                    }
            }
            std::vector<float> out;
            out.reserve(triangles.size() * 27);
            const std::array<float, 3> base{0.90f, 0.45f, 0.15f};
            for (const SurfaceTriangle& t : triangles)
                for (int i : t) {
                    cga::Vec3 n = normals[static_cast<size_t>(i)];
                    const double len = cga::norm(n);
                    n = len > 0 ? (1.0 / len) * n : cga::Vec3{0, 0, 1};
                    std::array<float, 3> c = base;
                    if (m_strain) {
                        const float s = float(std::min(1.0, strain[static_cast<size_t>(i)] / m_strainScale));
                        c = {0.15f + 0.8f * s, 0.35f * (1 - s) + 0.1f, 0.9f * (1 - s) + 0.1f};
                    }
                    push(out, r.position(i), n, c);
                }
            drawMesh(out, base, true);
            continue;
        }
        if (const CosseratBody* cable = CosseratBody::upcast(object)) {
            // A Cosserat rod: its tube skinned by the motors, a dark stripe showing the twist.
            const std::array<float, 3> base{0.20f, 0.55f, 0.80f}, stripe{0.08f, 0.15f, 0.30f};
            drawMesh(render_detail::cosseratTube(cable->rod(), base, stripe), base, true);
            continue;
        }
        const btRigidBody* body = btRigidBody::upcast(object);
        std::array<float, 3> colour{0.62f, 0.63f, 0.66f};
        if (body && body->isKinematicObject()) colour = {0.45f, 0.65f, 0.9f};
        else if (body && !body->isStaticObject()) colour = {0.85f, 0.72f, 0.48f};
        drawShape(object->getCollisionShape(), object->getWorldTransform(), colour);
    }
}

const std::vector<std::uint8_t>& OffscreenRenderer::finish() {
    glFinish();
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, m_width, m_height, GL_RGBA, GL_UNSIGNED_BYTE, m_pixels.data());
    for (int y = 0; y < m_height; ++y) {  // bottom-up RGBA to top-down RGB
        const std::uint8_t* src = m_pixels.data() + size_t(4) * size_t(m_width) * size_t(m_height - 1 - y);
        std::uint8_t* dst = m_rgb.data() + size_t(3) * size_t(m_width) * size_t(y);
        for (int x = 0; x < m_width; ++x) dst[3 * x] = src[4 * x], dst[3 * x + 1] = src[4 * x + 1], dst[3 * x + 2] = src[4 * x + 2];
    }
    return m_rgb;
}

}  // namespace CGAROD_ABI_NAMESPACE
}  // namespace cgarods
