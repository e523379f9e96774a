#pragma once
// Compiler attributes that not every supported compiler knows.

// A function returning a reference into one of its arguments (a map's or JSON object's element),
// not into the temporaries it is called with (a key built in the call): keeps GCC 14's
// -Wdangling-reference from flagging `const T& x = f(obj, "key")`. Empty where unknown (GCC 12).
#if defined(__has_cpp_attribute)
#if __has_cpp_attribute(gnu::no_dangling)
#define EGOWAM_NO_DANGLING [[gnu::no_dangling]]
#endif
#endif
#ifndef EGOWAM_NO_DANGLING
#define EGOWAM_NO_DANGLING
#endif
