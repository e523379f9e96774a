# Mesa's software rasteriser (llvmpipe, behind OSMesa) compiles its shaders through LLVM's C API
# in Mesa's libLLVM. Some LibTorch builds carry a copy of LLVM of their own (the TensorExpr fuser's)
# and export its symbols: Debian trixie's 2.6 exports ~600 of its names, 200 of the C API among them
# (pytorch/pytorch#96060, #87642). The dynamic linker binds every call to the first library in
# load order that defines the name, and LibTorch loads before OSMesa's libLLVM: Mesa then runs
# LibTorch's LLVM and OSMesaCreateContextExt crashes. Where this LibTorch exports LLVM's C API,
# every executable that links the simulator lists Mesa's libLLVM first among its libraries, so
# that Mesa's calls (and LibTorch's, which egowam never makes: it runs no TorchScript) find Mesa's
# LLVM. Sets EGOWAM_LLVM_AHEAD (the library, or empty) for egowam_sim's link options.
set(EGOWAM_LLVM_AHEAD "")
egowam_loaded_dependency(egowam_osmesa_llvm "${OSMESA_LIB}" libLLVM)
if(EGOWAM_TORCH_CPU_LIB AND egowam_osmesa_llvm AND CMAKE_NM)
  execute_process(COMMAND "${CMAKE_NM}" -D --defined-only "${EGOWAM_TORCH_CPU_LIB}"
                  COMMAND grep -m 1 -E " T LLVM[A-Z][A-Za-z]+$"
                  OUTPUT_VARIABLE egowam_torch_llvm OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(egowam_torch_llvm)
    set(EGOWAM_LLVM_AHEAD "${egowam_osmesa_llvm}")
    message(STATUS "egowam: ${EGOWAM_TORCH_CPU_LIB} exports LLVM's C API; executables that render list "
            "${EGOWAM_LLVM_AHEAD} (OSMesa's) ahead of it (cmake/llvm_ahead_of_torch.cmake)")
  endif()
endif()
