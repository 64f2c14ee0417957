#pragma once
namespace rigloop::services::dds { const char* EmbeddedQosXml(); }
