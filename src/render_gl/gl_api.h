// The OpenGL 4.5 core entry points the renderer uses, loaded at run time through the context's
// GetProcAddress (EGL or OSMesa), so that nothing links libGL/libOpenGL and the EGL and OSMesa
// paths can live in one process.
#pragma once

#include <GL/glcorearb.h>

#include <string>

#include <splatcast/core/result.h>

namespace splatcast::render_gl {

#define SPLATCAST_GL_FUNCTIONS(X)                                      \
  X(PFNGLGETSTRINGPROC, GetString)                                     \
  X(PFNGLGETSTRINGIPROC, GetStringi)                                   \
  X(PFNGLGETINTEGERVPROC, GetIntegerv)                                 \
  X(PFNGLGETINTEGERI_VPROC, GetIntegeri_v)                             \
  X(PFNGLGETERRORPROC, GetError)                                       \
  X(PFNGLCREATESHADERPROC, CreateShader)                               \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                               \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                             \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                                 \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                       \
  X(PFNGLDELETESHADERPROC, DeleteShader)                               \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                             \
  X(PFNGLATTACHSHADERPROC, AttachShader)                               \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                                 \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                               \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                     \
  X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                             \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                                   \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                   \
  X(PFNGLPROGRAMUNIFORM1IPROC, ProgramUniform1i)                       \
  X(PFNGLPROGRAMUNIFORM1UIPROC, ProgramUniform1ui)                     \
  X(PFNGLPROGRAMUNIFORM1FPROC, ProgramUniform1f)                       \
  X(PFNGLPROGRAMUNIFORM2FPROC, ProgramUniform2f)                       \
  X(PFNGLPROGRAMUNIFORM3FPROC, ProgramUniform3f)                       \
  X(PFNGLPROGRAMUNIFORM2IPROC, ProgramUniform2i)                       \
  X(PFNGLPROGRAMUNIFORM1FVPROC, ProgramUniform1fv)                     \
  X(PFNGLCREATEBUFFERSPROC, CreateBuffers)                             \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                             \
  X(PFNGLNAMEDBUFFERSTORAGEPROC, NamedBufferStorage)                   \
  X(PFNGLNAMEDBUFFERSUBDATAPROC, NamedBufferSubData)                   \
  X(PFNGLCLEARNAMEDBUFFERSUBDATAPROC, ClearNamedBufferSubData)         \
  X(PFNGLCOPYNAMEDBUFFERSUBDATAPROC, CopyNamedBufferSubData)           \
  X(PFNGLMAPNAMEDBUFFERRANGEPROC, MapNamedBufferRange)                 \
  X(PFNGLUNMAPNAMEDBUFFERPROC, UnmapNamedBuffer)                       \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                                   \
  X(PFNGLBINDBUFFERBASEPROC, BindBufferBase)                           \
  X(PFNGLDISPATCHCOMPUTEPROC, DispatchCompute)                         \
  X(PFNGLMEMORYBARRIERPROC, MemoryBarrier)                             \
  X(PFNGLFENCESYNCPROC, FenceSync)                                     \
  X(PFNGLCLIENTWAITSYNCPROC, ClientWaitSync)                           \
  X(PFNGLDELETESYNCPROC, DeleteSync)                                   \
  X(PFNGLFLUSHPROC, Flush)                                             \
  X(PFNGLFINISHPROC, Finish)                                           \
  X(PFNGLCREATEQUERIESPROC, CreateQueries)                             \
  X(PFNGLDELETEQUERIESPROC, DeleteQueries)                             \
  X(PFNGLQUERYCOUNTERPROC, QueryCounter)                               \
  X(PFNGLGETQUERYOBJECTUI64VPROC, GetQueryObjectui64v)      \
  X(PFNGLGETNAMEDBUFFERSUBDATAPROC, GetNamedBufferSubData)

struct GlApi {
#define SPLATCAST_GL_DECLARE(type, name) type name = nullptr;
  SPLATCAST_GL_FUNCTIONS(SPLATCAST_GL_DECLARE)
#undef SPLATCAST_GL_DECLARE

  using ProcLoader = void* (*)(const char* name);
  // Fills every pointer; kUnavailable naming the first entry point the driver does not have.
  Status Load(ProcLoader loader, const std::string& source);
};

}  // namespace splatcast::render_gl
