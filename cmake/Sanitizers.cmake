# VPI_SANITIZE: a comma-separated list for -fsanitize= (e.g. address,undefined), applied to every
# target of the project; UndefinedBehaviorSanitizer then stops at the first error.
set(VPI_SANITIZE "" CACHE STRING "Build with -fsanitize=<list> (e.g. address,undefined)")
if(VPI_SANITIZE)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    message(FATAL_ERROR "VPI_SANITIZE needs GCC or Clang")
  endif()
  add_compile_options(-fsanitize=${VPI_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${VPI_SANITIZE})
  if(VPI_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)
    add_link_options(-fno-sanitize-recover=undefined)
  endif()
endif()
