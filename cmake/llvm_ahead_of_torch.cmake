# Mesa's software rasteriser (llvmpipe, behind OSMesa and Mesa's EGL) compiles its shaders through LLVM's C API
# in Mesa's libLLVM. Some LibTorch builds carry a copy of LLVM of their own (the TensorExpr fuser's)
# and export its symbols: Debian trixie's 2.6 exports ~600 of its names, 200 of the C API among them
# (pytorch/pytorch#96060, #87642). The dynamic linker binds every call to the first library in
# load order that defines the name, and LibTorch loads before OSMesa's libLLVM: Mesa then runs
# LibTorch's LLVM and OSMesaCreateContextExt crashes. (Mesa is loaded at run time,
# src/sim/gl_context.h, but a library dlopen'ed later still binds to what the executable loaded.) Where this LibTorch exports LLVM's C API,
# every executable that links the simulator lists Mesa's libLLVM first among its libraries, so
# that Mesa's calls (and LibTorch's, which egowam never makes: it runs no TorchScript) find Mesa's
# LLVM. Sets EGOWAM_LLVM_AHEAD (the library, or empty) for egowam_sim's link options.
set(EGOWAM_LLVM_AHEAD "")
set(egowam_mesa_llvm "")
# The libraries of Mesa's that link libLLVM: OSMesa (to Mesa 25.0), the software DRI driver that
# Mesa's EGL opens (Mesa 22-24), the gallium library behind both (Mesa 24.1 on).
find_library(egowam_osmesa_lib NAMES libOSMesa.so.8 OSMesa)
file(GLOB egowam_mesa_libs /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/dri/swrast_dri.so
     /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libgallium-*.so)
foreach(lib ${egowam_osmesa_lib} ${egowam_mesa_libs})
  if(lib AND NOT egowam_mesa_llvm)
    egowam_loaded_dependency(egowam_mesa_llvm "${lib}" libLLVM)
  endif()
endforeach()
if(EGOWAM_TORCH_CPU_LIB AND egowam_mesa_llvm AND CMAKE_NM)
  execute_process(COMMAND "${CMAKE_NM}" -D --defined-only "${EGOWAM_TORCH_CPU_LIB}"
                  COMMAND grep -m 1 -E " T LLVM[A-Z][A-Za-z]+$"
                  OUTPUT_VARIABLE egowam_torch_llvm OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(egowam_torch_llvm)
    set(EGOWAM_LLVM_AHEAD "${egowam_mesa_llvm}")
    message(STATUS "egowam: ${EGOWAM_TORCH_CPU_LIB} exports LLVM's C API; executables that render list "
            "${EGOWAM_LLVM_AHEAD} (Mesa's) ahead of it (cmake/llvm_ahead_of_torch.cmake)")
  endif()
endif()
