# Warnings and sanitizers live on an INTERFACE target linked PRIVATE, so they never leak to users.
add_library(splatcast_build_flags INTERFACE)
target_compile_options(splatcast_build_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  -Wnon-virtual-dtor -Wno-missing-field-initializers)
if(SPLATCAST_WERROR)
  target_compile_options(splatcast_build_flags INTERFACE -Werror)
endif()
if(SPLATCAST_SANITIZE)
  target_compile_options(splatcast_build_flags INTERFACE -fsanitize=${SPLATCAST_SANITIZE}
    -fno-omit-frame-pointer)
  target_link_options(splatcast_build_flags INTERFACE -fsanitize=${SPLATCAST_SANITIZE})
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 + sanitizers: false maybe-uninitialized in libstdc++ (std::regex) breaks -Werror.
    target_compile_options(splatcast_build_flags INTERFACE -Wno-maybe-uninitialized)
    if(SPLATCAST_SANITIZE MATCHES "thread")
      # GCC warns that TSan cannot see std::atomic_thread_fence (used by Boost.Asio): -Werror.
      target_compile_options(splatcast_build_flags INTERFACE -Wno-tsan)
    endif()
  endif()
endif()
