// Anchors the library until the correction units land; removed by the first of them.
