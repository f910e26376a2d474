"""Transform feedback for the render tests: the viewer's vertex shader
linked with feedback varyings, and one instanced draw's outputs read back."""
import ctypes

import numpy as np


def feedback_program(source: str, varyings: list[str]):
    """The viewer's vertex shader linked for transform feedback (raw GL:
    pyglet's ShaderProgram cannot declare feedback varyings before linking)."""
    from pyglet import gl
    shader = gl.glCreateShader(gl.GL_VERTEX_SHADER)
    text = source.encode()
    buffer = ctypes.create_string_buffer(text)
    pointer = ctypes.cast(ctypes.pointer(ctypes.pointer(buffer)), ctypes.POINTER(ctypes.POINTER(gl.GLchar)))
    gl.glShaderSource(shader, 1, pointer, None)
    gl.glCompileShader(shader)
    status = gl.GLint()
    gl.glGetShaderiv(shader, gl.GL_COMPILE_STATUS, ctypes.byref(status))
    assert status.value, "the skinning shader does not compile"
    program = gl.glCreateProgram()
    gl.glAttachShader(program, shader)
    names = [ctypes.create_string_buffer(v.encode()) for v in varyings]
    array = (ctypes.POINTER(gl.GLchar) * len(names))(*[ctypes.cast(n, ctypes.POINTER(gl.GLchar)) for n in names])
    gl.glTransformFeedbackVaryings(program, len(names), array, gl.GL_INTERLEAVED_ATTRIBS)
    gl.glLinkProgram(program)
    gl.glGetProgramiv(program, gl.GL_LINK_STATUS, ctypes.byref(status))
    assert status.value, "the skinning shader does not link for transform feedback"
    return program


def capture(buffer, count: int, instances: int, width: int) -> np.ndarray:
    """Draw ``count`` vertices of ``buffer`` (a gl_draw.MeshBuffer, its program
    in use) as ``instances`` instanced points with rasterising off, and read
    back the interleaved feedback: (instances, count, width) float32."""
    from pyglet import gl
    out = gl.GLuint()
    gl.glGenBuffers(1, ctypes.byref(out))
    gl.glBindBuffer(gl.GL_TRANSFORM_FEEDBACK_BUFFER, out)
    gl.glBufferData(gl.GL_TRANSFORM_FEEDBACK_BUFFER, instances * count * width * 4, None,
                    gl.GL_STATIC_READ)
    gl.glBindBufferBase(gl.GL_TRANSFORM_FEEDBACK_BUFFER, 0, out)
    gl.glEnable(gl.GL_RASTERIZER_DISCARD)
    buffer.vao.bind()
    gl.glBeginTransformFeedback(gl.GL_POINTS)
    gl.glDrawArraysInstanced(gl.GL_POINTS, 0, count, instances)
    gl.glEndTransformFeedback()
    gl.glBindVertexArray(0)
    gl.glDisable(gl.GL_RASTERIZER_DISCARD)
    result = np.empty((instances, count, width), np.float32)
    gl.glGetBufferSubData(gl.GL_TRANSFORM_FEEDBACK_BUFFER, 0, result.nbytes, result.ctypes.data)
    gl.glDeleteBuffers(1, ctypes.byref(out))
    return result
