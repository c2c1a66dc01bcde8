# Writes a header with the self-contained IDL text of each message family, for the MCAP
# schemas (encoding "omgidl"): common.idl first, then the family's file without its
# #include lines, so that an independent decoder needs nothing but the recording.
# Usage: cmake -DIDL_DIR=... -DOUTPUT=... -DFAMILIES="a;b" -P embed_idl.cmake
file(READ ${IDL_DIR}/common.idl common_text)
set(out "// Generated from idl/*.idl by services/record/cmake/embed_idl.cmake. Do not edit.\n")
string(APPEND out "#pragma once\n#include <map>\n#include <string>\n\n")
string(APPEND out "namespace harrier::record::generated {\n\n")
string(APPEND out "inline const std::map<std::string, std::string>& IdlTexts() {\n")
string(APPEND out "  static const std::map<std::string, std::string> texts = {\n")
foreach(family IN LISTS FAMILIES)
  file(READ ${IDL_DIR}/${family}.idl raw)
  string(REGEX REPLACE "#include[^\n]*\n" "" body "${raw}")
  if(family STREQUAL "common")
    set(text "${common_text}")
  else()
    set(text "${common_text}\n${body}")
  endif()
  string(APPEND out "    {\"${family}\", R\"harrier_idl(${text})harrier_idl\"},\n")
endforeach()
string(APPEND out "  };\n  return texts;\n}\n\n}  // namespace harrier::record::generated\n")
file(WRITE ${OUTPUT}.tmp "${out}")
file(COPY_FILE ${OUTPUT}.tmp ${OUTPUT} ONLY_IF_DIFFERENT)
